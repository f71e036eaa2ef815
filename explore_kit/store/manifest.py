"""What made a folder of results: the commit, the command, the package versions and the CPU.

A seeded run gives the same numbers, bit for bit, only with the same versions of the packages
in `VERSION_KEYS` and on a CPU that takes the same code paths in torch and MKL: torch picks its
vector kernels by the CPU's instruction set (`torch.backends.cpu.get_cpu_capability()`: AVX2,
AVX512, ...) and MKL its own by vendor and instruction set, and a wider kernel adds in another
order. `versions_differ` compares a saved manifest with this machine on both.
"""

import json
import platform
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import torch

VERSION_KEYS = ("python", "torch", "numpy", "pybullet")
"""What can change the numbers of a run with the same seed: results are bit for bit the same
only with the same versions of these (and on the same kind of CPU, `CPU_KEYS`)."""

CPU_KEYS = ("torch_cpu_capability", "cpu_vendor")
"""The CPU's facts that choose torch's and MKL's kernels, hence a run's last bits."""

ROOT = Path(__file__).resolve().parents[2]
"""The checkout (or site-packages) folder that holds the explore_kit package."""


def package_versions() -> dict:
    """Versions of Python and of the packages that can change the numbers."""
    versions = {"python": platform.python_version()}
    for name in ("explore_kit", "torch", "numpy", "pybullet", "rerun-sdk", "gymnasium"):
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            versions[name] = None
    return versions


def cpu_vendor() -> str:
    """The CPU's vendor string ("GenuineIntel", "AuthenticAMD", ...), or the platform's
    processor name where /proc/cpuinfo is not there (macOS, Windows)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("vendor_id"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cpu_platform() -> dict:
    """The CPU facts in `CPU_KEYS`, e.g. {"torch_cpu_capability": "AVX2", "cpu_vendor": "AuthenticAMD"}."""
    return {"torch_cpu_capability": torch.backends.cpu.get_cpu_capability(), "cpu_vendor": cpu_vendor()}


NOT_RECORDED = "not recorded"
"""What `versions_differ` says of a CPU fact that an older manifest did not record."""


def versions_differ(out_dir) -> dict:
    """{key: (saved, now)} for each package version in `VERSION_KEYS` and each CPU fact in
    `CPU_KEYS` where out_dir/manifest.json differs from this machine; empty: a rerun here gives
    the same numbers, bit for bit. A CPU fact the manifest lacks counts as differing (saved:
    "not recorded"): nothing says the run was made on a CPU like this one."""
    manifest = Path(out_dir) / "manifest.json"
    if not manifest.is_file():
        return {}
    saved = json.loads(manifest.read_text())
    versions, cpu = saved.get("versions", {}), saved.get("cpu", {})
    now_versions, now_cpu = package_versions(), cpu_platform()
    differ = {k: (versions.get(k), now_versions.get(k)) for k in VERSION_KEYS
              if versions.get(k) != now_versions.get(k)}
    differ.update({k: (cpu.get(k, NOT_RECORDED), now_cpu[k]) for k in CPU_KEYS
                   if cpu.get(k, NOT_RECORDED) != now_cpu[k]})
    return differ


def git_commit() -> tuple[str | None, bool]:
    """The checkout's commit, and whether library or map files have uncommitted changes."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "explore_kit", "maps"],
                               cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None, False
    return commit, bool(dirty)


def invocation_command() -> str:
    """This process's command line, as the user typed it ("explore-kit study --out ..."); the
    CLI run as `python -m explore_kit.cli` is written as explore-kit too (the same command)."""
    script = Path(sys.argv[0])
    cli = script.name == "explore-kit" or (script.name == "cli.py" and script.parent.name == "explore_kit")
    return "explore-kit " + " ".join(sys.argv[1:]) if cli else " ".join(sys.argv)
