"""The command line's argument types: seeds, counts and names, each with the limits it takes;
and the one sentence a failed file operation gets (`os_error_message`).

Each type is an argparse `type=`: it turns the text typed into a value, or raises
argparse.ArgumentTypeError with one sentence that says what was expected.
"""

from __future__ import annotations

import argparse

MAX_SEED = 2**32 - 1
"""Largest seed every command takes: 2**32 - 1, numpy's legacy RandomState range (torch's
manual_seed stops at 2**64 - 1, and runs add offsets such as seed + 10,000 to their seed)."""
MAX_SEEDS = 1000
"""Most seeds `reproduce --seeds` takes: each is one training run per reward (a range like
0-4294967295 would otherwise build a list of four billion runs)."""


def seed(text: str) -> int:
    """A seed: a whole number in [0, MAX_SEED]."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a seed (a whole number), got {text!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"a seed must be between 0 and {MAX_SEED} (2**32 - 1), "
                                         f"got {value}")
    return value


def seeds(text: str) -> list[int]:
    """'0,1,2' or '0-9' (both ends included) -> a list of distinct seeds in [0, MAX_SEED]."""
    seeds = []
    for part in (p.strip() for p in text.split(",") if p.strip()):
        first, _, last = part.partition("-")
        try:
            first = int(first)
            last = int(last) if last else first  # '5' and, as before, '5-' are seed 5
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected seeds like 0,1,2 or 0-9, got {text!r}") from None
        for seed in (first, last):
            if not 0 <= seed <= MAX_SEED:
                raise argparse.ArgumentTypeError(
                    f"a seed must be between 0 and {MAX_SEED} (2**32 - 1), got {seed} in {text!r}")
        if last < first:
            raise argparse.ArgumentTypeError(f"the seed range {part!r} runs backwards: write "
                                             f"{last}-{first}")
        if len(seeds) + last - first + 1 > MAX_SEEDS:
            raise argparse.ArgumentTypeError(f"at most {MAX_SEEDS} seeds (each is one training run "
                                             f"per reward), got more in {text!r}")
        seeds += range(first, last + 1)
    if not seeds:
        raise argparse.ArgumentTypeError("give at least one seed")
    seen = set()
    for seed in seeds:
        if seed in seen:
            raise argparse.ArgumentTypeError(f"seed {seed} is given twice in {text!r}: each seed "
                                             f"is one run, give it once")
        seen.add(seed)
    return seeds


def names(text: str) -> list[str]:
    """'a,b,c' -> ['a', 'b', 'c']; 'none' -> []."""
    return [] if text.strip() == "none" else [t.strip() for t in text.split(",") if t.strip()]


MAX_COUNT = 10**9
"""Largest count any option takes (episodes, jobs, frames, ...): far beyond any run, and below
the 2**63 where numpy, range() and tqdm fail with an OverflowError."""


def int_at_least(minimum: int, meaning: str):
    """An argparse type: a whole number in [minimum, MAX_COUNT], else "must be <meaning>, got N"."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be {meaning}, got {value}")
        if value > MAX_COUNT:
            raise argparse.ArgumentTypeError(f"must be at most {MAX_COUNT:,}, got {value}")
        return value
    return parse


positive_int = int_at_least(1, "at least 1")
non_negative_int = int_at_least(0, "0 (never) or more")


def os_error_message(err: OSError, args) -> str:
    """One sentence for a failed file operation: the reason and the path (the file if the
    error names one, else the command's output option)."""
    reason = err.strerror or str(err) or type(err).__name__
    if err.filename is not None:
        second = f" -> '{err.filename2}'" if err.filename2 is not None else ""
        return f"{reason}: '{err.filename}'{second}."
    for option in ("out", "rrd", "json"):
        value = getattr(args, option, None)
        if value:
            return f"{reason} while writing --{option} '{value}'."
    return f"{reason}."
