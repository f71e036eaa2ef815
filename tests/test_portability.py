"""Portability: the kit without pybullet, and its dependencies on other platforms.

pybullet has wheels on PyPI for Linux x86-64 only, so pyproject.toml asks for it there
(environment markers) and as the `[pybullet]` extra elsewhere; without it ExploreEnv's default
world is the numba twin.

1. In a subprocess where `import pybullet` fails: `import explore_kit` works, ExploreEnv()
   runs an episode on the twin and says so once, sim="pybullet" is refused in one sentence,
   and `explore-kit demo` runs.
2. The kit's runtime dependencies (pyproject.toml's [project] dependencies, markers included)
   are resolved for Windows x86-64, macOS arm64 and manylinux x86-64 and aarch64, Python 3.11,
   wheels only, with `uv pip compile --python-platform` (uv evaluates markers for the target
   platform; pip's --platform evaluates them for the running machine, so it cannot).
   It needs PyPI (skipped, with the reason, when PyPI is unreachable or uv is not installed:
   uv is in the [test] extra); about 4 s per platform here with a cold cache, 20 s in all.
"""

import os
import re
import shutil
import subprocess
import sys
import textwrap
import tomllib
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

BLOCK_PYBULLET = textwrap.dedent("""
    import importlib.abc, sys

    class NoPybullet(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name == "pybullet" or name.startswith("pybullet."):
                raise ImportError(f"No module named {name!r}")
            return None

    sys.meta_path.insert(0, NoPybullet())
    sys.modules.pop("pybullet", None)
""")


def run_without_pybullet(code: str, timeout: int = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCK_PYBULLET + textwrap.dedent(code)],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def test_without_pybullet_the_kit_runs_on_the_twin_and_says_so_once():
    result = run_without_pybullet("""
        import warnings
        warnings.simplefilter("default")
        import explore_kit
        from explore_kit import ExploreEnv
        from explore_kit.cli import main

        env = ExploreEnv("map1", explore_kit.EnvConfig(max_steps=30))
        assert env.sim == "twin", env.sim
        env.reset(seed=0)
        done, steps = False, 0
        while not done:
            _, _, terminated, truncated, info = env.step(steps % 3)
            done, steps = terminated or truncated, steps + 1
        print("EPISODE", steps, info["coverage"] > 0)
        env.close()
        ExploreEnv("map2", sim=None).close()   # a second default env: no second notice
        try:
            ExploreEnv("map1", sim="pybullet")
        except ImportError as err:
            print("REFUSED", err)
        assert main(["demo", "--episodes", "1"]) == 0
    """)
    assert result.returncode == 0, result.stderr[-3000:]
    notice = "pybullet is not installed on this platform: the kit runs on the twin world (sim='twin')"
    assert result.stderr.count(notice) == 1, result.stderr
    assert re.search(r"^EPISODE \d+ True$", result.stdout, re.M), result.stdout
    refused = re.search(r"^REFUSED (.*)$", result.stdout, re.M)
    assert refused, result.stdout
    assert "pybullet is not installed" in refused.group(1) and "sim='twin'" in refused.group(1)
    assert refused.group(1).count(". ") == 0, "the refusal is one sentence"
    assert re.search(r"^episode 0: .* explored .* of Map-1$", result.stdout, re.M), result.stdout


def test_with_pybullet_the_default_stays_pybullet():
    pytest.importorskip("pybullet")
    from explore_kit import ExploreEnv

    env = ExploreEnv("map1")
    assert env.sim == "pybullet"
    env.close()


PLATFORMS = {
    "win_amd64": "x86_64-pc-windows-msvc",
    "macosx_arm64": "aarch64-apple-darwin",
    "manylinux_x86_64": "x86_64-manylinux_2_28",
    "manylinux_aarch64": "aarch64-manylinux_2_28",
}
"""The platforms the kit installs on from wheels alone, as uv's --python-platform names them.
Not Intel Macs: rerun-sdk has no macOS x86-64 wheel after 0.26 (the kit needs >= 0.41)."""

NETWORK_ERROR = re.compile(r"(?i)failed to fetch|dns error|connect(ion)? (error|refused|timed out)|"
                           r"network|offline")


def uv_binary() -> str | None:
    try:
        import uv
        return uv.find_uv_bin()
    except (ImportError, FileNotFoundError):
        return shutil.which("uv")


def pypi_reachable() -> bool:
    try:
        urllib.request.urlopen("https://pypi.org/simple/pip/", timeout=15).close()
        return True
    except OSError:
        return False


@pytest.fixture(scope="module")
def uv():
    binary = uv_binary()
    if binary is None:
        pytest.skip("uv is not installed (pip install uv, or the kit's [test] extra): "
                    "it resolves dependencies for other platforms")
    if not pypi_reachable():
        pytest.skip("PyPI (https://pypi.org/simple) is unreachable: cannot resolve the kit's "
                    "dependencies for other platforms")
    return binary


def runtime_requirements() -> list[str]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]


def source_builds(stderr: str) -> list[str]:
    """The packages uv says would need a source build."""
    names = re.findall(r"Wheels are required for `([^`]+)`", stderr)
    names += re.findall(r"([A-Za-z0-9_.\-]+)(?:[<>=!~][^ ]*)? has no (?:usable )?wheels", stderr)
    return sorted(set(names))


@pytest.mark.parametrize("platform", PLATFORMS)
def test_the_dependencies_install_from_wheels_alone(uv, platform, tmp_path):
    requirements = tmp_path / "requirements.in"
    requirements.write_text("\n".join(runtime_requirements()) + "\n")
    env = {**os.environ, "UV_CACHE_DIR": str(tmp_path / "uv-cache"), "UV_NO_CONFIG": "1"}
    result = subprocess.run(
        [uv, "pip", "compile", str(requirements), "--python-platform", PLATFORMS[platform],
         "--python-version", "3.11", "--only-binary", ":all:",
         "--default-index", "https://pypi.org/simple", "--no-header", "--no-annotate"],
        capture_output=True, text=True, timeout=600, env=env)
    if result.returncode != 0:
        builds = source_builds(result.stderr)
        if not builds and NETWORK_ERROR.search(result.stderr):
            pytest.skip(f"{platform}: the index could not be read: {result.stderr.strip()[-300:]}")
        assert False, (f"{platform}: the kit's dependencies do not install from wheels alone; "
                       f"would need a source build: {', '.join(builds) or '?'}\n"
                       f"{result.stderr.strip()[-2000:]}")
    pinned = {line.split("==")[0].lower() for line in result.stdout.splitlines() if "==" in line}
    for name in ("torch", "numba", "rerun-sdk", "numpy", "gymnasium"):
        assert name in pinned, f"{platform}: {name} is missing from the resolution"
    assert ("pybullet" in pinned) == (platform == "manylinux_x86_64"), (
        f"{platform}: pybullet {'is' if 'pybullet' in pinned else 'is not'} in the resolution: "
        "the environment marker should ask for it on Linux x86-64 only")


def test_an_unmarked_pybullet_would_need_a_source_build_on_windows(uv, tmp_path):
    """The check itself: without the marker, Windows would need pybullet built from source."""
    requirements = tmp_path / "requirements.in"
    requirements.write_text("pybullet>=3.2.6\n")
    env = {**os.environ, "UV_CACHE_DIR": str(tmp_path / "uv-cache"), "UV_NO_CONFIG": "1"}
    result = subprocess.run(
        [uv, "pip", "compile", str(requirements), "--python-platform", PLATFORMS["win_amd64"],
         "--python-version", "3.11", "--only-binary", ":all:",
         "--default-index", "https://pypi.org/simple"],
        capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode != 0
    assert source_builds(result.stderr) == ["pybullet"], result.stderr
