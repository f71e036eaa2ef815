"""An offline wheelhouse: every wheel a lab install of the kit needs on one platform, in one
folder an instructor copies to a USB stick (`explore-kit wheelhouse --platform TAG --out DIR`).

The folder gets the kit's own wheel (built from this checkout), the wheels of its `[lab]`
requirements for TAG and one Python version (`pip download --only-binary=:all: --platform ...
--python-version ...`: wheels only, so no compiler is ever needed), a `requirements.txt` that
pins every one of them, and a `README.txt` that says how to install with no network:

    python -m pip install --no-index --find-links DIR "explore_kit[lab]"

pip evaluates environment markers (`; sys_platform == 'win32'`) for the machine it runs on, not
for `--platform` (from Linux, torch's Windows wheel would ask for Linux's CUDA wheels and
colorama would be left out); so pip runs here with the markers of TAG (`_PIP_FOR_PLATFORM`),
and the wheels it fetched are then walked again with TAG's markers (`needed`): a wheelhouse
that misses one of them is an error, and gets no README.txt.

Sizes are in bytes, times in seconds.
"""

from __future__ import annotations

import email.parser
import platform as host
import re
import subprocess
import sys
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

KIT = "explore_kit"
LAB_EXTRA = "lab"
EXAMPLE_TAGS = ("manylinux_2_28_x86_64", "manylinux_2_28_aarch64", "macosx_14_0_arm64", "win_amd64")
"""The four platforms docs/install.md gives a route for, as wheel platform tags (macOS 14:
torch 2.13.0's macOS wheel is tagged macosx_14_0_arm64, and macosx_13_0_arm64 finds none)."""

_TAG = re.compile(r"^(?:manylinux_2_(?P<glibc>\d+)_(?P<linux>x86_64|aarch64)"
                  r"|manylinux2014_(?P<legacy>x86_64|aarch64)"
                  r"|macosx_(?P<mac_major>\d+)_(?P<mac_minor>\d+)_(?P<mac>arm64|x86_64)"
                  r"|win_(?P<win>amd64|arm64))$")
_MACHINE = {"x86_64": "x86_64", "aarch64": "aarch64", "arm64": "arm64", "amd64": "AMD64"}
_WIN_MACHINE = {"amd64": "AMD64", "arm64": "ARM64"}
_PIP_FOR_PLATFORM = """
import json, sys
from pip._vendor.packaging import markers
environment = json.loads(sys.argv[1])
markers.default_environment = lambda: dict(environment)
from pip._internal.cli.main import main
sys.exit(main(sys.argv[2:]))
"""
"""pip, run with `default_environment` (the machine's marker values, which pip's resolver reads)
replaced by the target platform's, so that pip's own resolver reads TAG's markers."""


def check_platform(tag: str) -> str:
    """`tag` if it is a wheel platform tag the kit can make a wheelhouse for, else a ValueError
    in one sentence naming the tags it takes."""
    if not _TAG.match(tag):
        raise ValueError(f"unknown platform tag {tag!r}: give a wheel platform tag such as "
                         f"{', '.join(EXAMPLE_TAGS[:-1])} or {EXAMPLE_TAGS[-1]}")
    return tag


def this_platform() -> str:
    """This machine's platform tag, in the form check_platform takes (e.g. manylinux_2_36_x86_64)."""
    machine = host.machine().lower()
    if sys.platform == "win32":
        return "win_arm64" if machine in ("arm64", "aarch64") else "win_amd64"
    if sys.platform == "darwin":
        major = int(host.mac_ver()[0].split(".")[0] or 11)
        return f"macosx_{major}_0_{'arm64' if machine == 'arm64' else 'x86_64'}"
    libc, version = host.libc_ver()
    minor = int(version.split(".")[1]) if libc == "glibc" and "." in version else 17
    return f"manylinux_2_{minor}_{'aarch64' if machine in ('aarch64', 'arm64') else 'x86_64'}"


def pip_platforms(tag: str) -> list[str]:
    """The tags given to pip's --platform for `tag`. pip takes a manylinux_2_N tag literally, so
    a glibc-2.N machine's older tags (2_N down to 2_17, and manylinux2014) are listed too: many
    wheels (pybullet's) carry only manylinux_2_17 / manylinux2014. macOS and Windows tags pip
    widens itself."""
    match = _TAG.match(check_platform(tag))
    arch = match["linux"] or match["legacy"]
    if arch is None:
        return [tag]
    newest = int(match["glibc"] or 17)
    return [f"manylinux_2_{n}_{arch}" for n in range(newest, 16, -1)] + [f"manylinux2014_{arch}"]


def marker_environment(tag: str, python_version: str) -> dict[str, str]:
    """The values of PEP 508 environment markers on a machine of platform `tag` running CPython
    `python_version` ('3.11'), for packaging.markers.Marker.evaluate."""
    match = _TAG.match(check_platform(tag))
    if match["win"]:
        system, sys_platform, os_name, machine = "Windows", "win32", "nt", _WIN_MACHINE[match["win"]]
    elif match["mac"]:
        system, sys_platform, os_name, machine = "Darwin", "darwin", "posix", _MACHINE[match["mac"]]
    else:
        system, sys_platform, os_name = "Linux", "linux", "posix"
        machine = _MACHINE[match["linux"] or match["legacy"]]
    full = python_version if python_version.count(".") == 2 else f"{python_version}.0"
    return {"os_name": os_name, "sys_platform": sys_platform, "platform_system": system,
            "platform_machine": machine, "platform_release": "", "platform_version": "",
            "python_version": ".".join(full.split(".")[:2]), "python_full_version": full,
            "implementation_name": "cpython", "implementation_version": full,
            "platform_python_implementation": "CPython", "extra": ""}


def check_out(out: Path) -> Path:
    """`out` if the wheelhouse may be written there: a new folder, or an empty one. An existing
    file or non-empty folder is refused in one sentence (the kit never writes over what the
    user had)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file: give a new or empty folder for the wheelhouse")
    if out.is_dir() and any(out.iterdir()):
        raise ValueError(f"--out {out} is not empty: give a new or empty folder, the wheelhouse "
                         "never writes over files that are there")
    return out


def kit_source() -> Path:
    """The checkout this kit runs from (the folder with its pyproject.toml), whose wheel goes in
    the wheelhouse; a ValueError in one sentence when the kit was installed from a wheel."""
    root = Path(__file__).resolve().parents[2]
    pyproject = root / "pyproject.toml"
    if not pyproject.is_file() or f'name = "{KIT}"' not in pyproject.read_text(encoding="utf-8"):
        raise ValueError("the kit's source (its pyproject.toml) is not next to the installed "
                         "package: run explore-kit wheelhouse from a checkout of the kit")
    return root


@dataclass(frozen=True)
class Wheel:
    """One wheel file: its project name (canonical), version and requirements (Requires-Dist)."""

    path: Path
    name: str
    version: str
    requires: tuple[str, ...]


def read_wheel(path: Path) -> Wheel:
    """The name, version and Requires-Dist lines of the wheel at `path` (its METADATA)."""
    from packaging.utils import canonicalize_name

    with zipfile.ZipFile(path) as archive:
        meta = next(n for n in archive.namelist()
                    if n.count("/") == 1 and n.endswith(".dist-info/METADATA"))
        message = email.parser.BytesParser().parsebytes(archive.read(meta), headersonly=True)
    return Wheel(Path(path), canonicalize_name(message["Name"]), message["Version"],
                 tuple(message.get_all("Requires-Dist") or ()))


def needed(wheels: dict[str, Wheel], roots: list[str], env: dict[str, str]):
    """Walk the requirements from `roots` through `wheels` (by canonical name) with the markers
    of `env`. Returns (reached, missing): the names of the wheels reached, and the requirement
    strings no wheel in `wheels` satisfies (absent, or of a version outside the specifier)."""
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    reached: dict[str, set[str]] = {}
    missing: list[str] = []
    todo = [Requirement(r) for r in roots]
    while todo:
        req = todo.pop()
        name = canonicalize_name(req.name)
        wheel = wheels.get(name)
        if wheel is None or (req.specifier and not req.specifier.contains(wheel.version, prereleases=True)):
            missing.append(str(req))
            continue
        extras = reached.get(name)
        if extras is not None and set(req.extras) <= extras:
            continue
        extras = reached.setdefault(name, set())
        extras.update(req.extras)
        for line in wheel.requires:
            sub = Requirement(line)
            if sub.marker is None or any(sub.marker.evaluate({**env, "extra": extra})
                                         for extra in ("", *extras)):
                todo.append(Requirement(str(sub).split(";")[0]))
    return sorted(reached), sorted(set(missing))


def _pip(args: list[str], environment: dict[str, str] | None = None) -> None:
    """Run `python -m pip ARGS` (with `environment`: pip reading those marker values, see
    _PIP_FOR_PLATFORM); its output goes to the terminal, a failure becomes one ValueError
    sentence with pip's last error line."""
    import json

    command = ([sys.executable, "-m", "pip"] if environment is None else
               [sys.executable, "-c", _PIP_FOR_PLATFORM, json.dumps(environment)])
    result = subprocess.run(command + args, stderr=subprocess.PIPE, text=True)
    if result.stderr:
        sys.stderr.write(result.stderr)
    if result.returncode != 0:
        lines = [line.strip() for line in result.stderr.splitlines() if line.strip()]
        last = next((line for line in reversed(lines) if line.startswith("ERROR")), lines[-1] if lines else "")
        raise ValueError(f"pip {args[0]} failed ({last.removeprefix('ERROR: ').rstrip('.')}); "
                         "what it fetched so far is left in the wheelhouse folder")


def download(requirements: list[str], dest: Path, tag: str, python_version: str) -> None:
    """`pip download` of `requirements` and all they need into `dest`: wheels only, for
    platform `tag` and CPython `python_version` ('3.11'), environment markers read for `tag`."""
    args = ["download", "--dest", str(dest), "--only-binary=:all:", "--implementation", "cp",
            "--python-version", python_version, "--progress-bar", "off"]
    for platform_tag in pip_platforms(tag):
        args += ["--platform", platform_tag]
    _pip(args + list(requirements), environment=marker_environment(tag, python_version))


def cuda_wheels(requirement: str, tag: str, python_version: str, scratch: Path) -> list[str]:
    """The CUDA packages (nvidia-*, cuda-*) that installing `requirement` (torch==X) on `tag`
    would bring, from pip's dry run (metadata only: a few seconds, no wheel fetched where the
    index serves metadata); `scratch` is a folder for its report."""
    import json

    report = Path(scratch) / "torch-report.json"
    args = ["install", "--dry-run", "--ignore-installed", "--quiet", "--only-binary=:all:",
            "--implementation", "cp", "--python-version", python_version,
            "--target", str(Path(scratch) / "unused"), "--report", str(report)]
    for platform_tag in pip_platforms(tag):
        args += ["--platform", platform_tag]
    _pip(args + [requirement], environment=marker_environment(tag, python_version))
    names = [item["metadata"]["name"].lower() for item in json.loads(report.read_text())["install"]]
    report.unlink()
    return sorted(n for n in names if n.startswith(("nvidia-", "cuda-")))


def refuse_cuda(torch: str, tag: str, python_version: str) -> None:
    """A ValueError in one sentence if `torch` (torch==X) on `tag` would be its CUDA build."""
    import tempfile

    with tempfile.TemporaryDirectory() as scratch:
        cuda = cuda_wheels(torch, tag, python_version, Path(scratch))
    if cuda:
        raise ValueError(f"{torch} for {tag} is its CUDA build on the indexes pip reads here "
                         f"({len(cuda)} CUDA packages besides): let pip find torch's CPU build "
                         "(PyTorch's CPU wheel index in PIP_EXTRA_INDEX_URL, or the wheel's folder "
                         "in PIP_FIND_LINKS), or pass --allow-cuda")


def wheels_in(folder: Path) -> dict[str, Wheel]:
    """Every wheel in `folder`, by canonical project name."""
    return {w.name: w for w in map(read_wheel, sorted(Path(folder).glob("*.whl")))}


PINNED = ("torch", "rerun-sdk")
"""Taken at the version this kit runs with: torch (the same numbers; never a newer one by
surprise) and rerun-sdk (a recording opens in the viewer of the version that wrote it; and
unpinned, pip tried six rerun-sdk wheels of 150 MB for win_amd64, as its notebook extra needs a
rerun-notebook of the same version and the index had none past 0.41)."""


def version_pins() -> list[str]:
    """`NAME==X.Y.Z` for each of PINNED, the versions running here without a local label
    (torch 2.13.0+cpu gives torch==2.13.0). Where pip's indexes hold a CPU build of that torch
    (X.Y.Z+cpu) pip takes it, as a local label sorts after the plain version."""
    from importlib.metadata import version

    return [f"{name}=={version(name).split('+')[0]}" for name in PINNED]


@dataclass(frozen=True)
class Wheelhouse:
    """What build_wheelhouse made: the folder, its wheels (`count`, `size` in bytes), the
    CUDA wheels among them (torch's CUDA build: see docs/install.md) and the wall time [s]."""

    out: Path
    platform: str
    count: int
    size: int
    cuda: tuple[str, ...]
    seconds: float


def build_wheelhouse(platform: str, out: Path, python_version: str | None = None,
                     extras: tuple[str, ...] = (LAB_EXTRA,), with_dependencies: bool = True,
                     requirements: list[str] | None = None, allow_cuda: bool = False) -> Wheelhouse:
    """Write a wheelhouse for `platform` (a wheel platform tag) and CPython `python_version`
    (default: this interpreter's, e.g. '3.11') into the new or empty folder `out`.

    It holds the kit's wheel with `extras`, and, `with_dependencies`, every wheel they need on
    `platform` (torch and rerun-sdk pinned by version_pins). Where that torch would be its CUDA
    build (nvidia wheels besides, as on PyPI for Linux), it is refused before any download
    unless `allow_cuda`. `requirements` replaces the kit as what is installed (the kit is then
    not built): a small wheelhouse of other packages, as the tests make."""
    check_platform(platform)
    out = check_out(out)
    python_version = python_version or f"{sys.version_info.major}.{sys.version_info.minor}"
    env = marker_environment(platform, python_version)
    start = time.perf_counter()
    if requirements is None and with_dependencies and not allow_cuda:
        refuse_cuda(version_pins()[0], platform, python_version)
    out.mkdir(parents=True, exist_ok=True)
    if requirements is None:
        _pip(["wheel", "--no-deps", "--wheel-dir", str(out), "--progress-bar", "off", str(kit_source())])
        kit = read_wheel(next(out.glob(f"{KIT}-*.whl")))
        roots = [f"{KIT}[{','.join(extras)}]=={kit.version}" if extras else f"{KIT}=={kit.version}"]
        fetch = version_pins() + needed({kit.name: kit}, roots, env)[1] if with_dependencies else []
    else:
        roots, fetch = list(requirements), list(requirements)
    if fetch:
        download(fetch, out, platform, python_version)
    wheels = wheels_in(out)
    reached, missing = needed(wheels, roots, env) if with_dependencies else (sorted(wheels), [])
    if missing:
        raise ValueError(f"the wheelhouse in {out} misses {', '.join(missing)} for {platform}: "
                         "pip left them out, so it would not install offline")
    write_instructions(out, [wheels[n] for n in reached], roots, platform, python_version)
    return Wheelhouse(out, platform, len(wheels), sum(w.path.stat().st_size for w in wheels.values()),
                      tuple(sorted(n for n in wheels if n.startswith(("nvidia-", "cuda-")))),
                      time.perf_counter() - start)


def write_instructions(out: Path, wheels: list[Wheel], roots: list[str], platform: str,
                       python_version: str) -> None:
    """requirements.txt (every wheel `platform` needs, pinned: the lock) and README.txt (how to
    install from the folder with no network) in `out`."""
    pins = sorted(f"{w.name}=={w.version}" for w in wheels if w.name != KIT.replace("_", "-"))
    kit = [r for r in roots if r.startswith(KIT)]
    (out / "requirements.txt").write_text(
        f"# The wheels this folder holds for {platform}, CPython {python_version}: install with\n"
        f"#   python -m pip install --no-index --find-links . -r requirements.txt\n"
        + "".join(f"{line}\n" for line in kit + pins), encoding="utf-8")
    target = kit[0].split("==")[0] if kit else " ".join(roots)
    (out / "README.txt").write_text(
        f"An offline wheelhouse for {platform}, CPython {python_version}: {len(wheels)} "
        f"wheel{'s' if len(wheels) != 1 else ''}, "
        f"no compiler and no network needed.\n\n"
        f"Copy this folder to the machine (e.g. as ./wheelhouse), make a virtual environment with "
        f"Python {python_version}, and install from the folder alone:\n\n"
        f"  Linux, macOS:  python{python_version} -m venv .venv\n"
        f"                 .venv/bin/python -m pip install --no-index --find-links wheelhouse \"{target}\"\n"
        f"  Windows:       py -{python_version} -m venv .venv\n"
        f"                 .venv\\Scripts\\python -m pip install --no-index --find-links wheelhouse \"{target}\"\n\n"
        f"requirements.txt pins every wheel here (-r wheelhouse/requirements.txt installs exactly "
        f"those). Without pybullet (all but Linux x86-64) the kit runs in its twin world, "
        f"sim='twin', and says so once.\n", encoding="utf-8")
