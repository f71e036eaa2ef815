"""`explore-kit wheelhouse`: a folder of wheels that installs with no network (`pip install
--no-index --find-links DIR`), for this platform or another.

1. Bad input gets one sentence: an unknown platform tag, an existing non-empty --out (whose
   files are left as they were).
2. Environment markers are read for the target platform, not this machine (pure functions).
3. The kit's own wheel, in a wheelhouse made here (`--kit-only`), installs into a fresh venv
   with --no-index, and the installed copy (not the checkout) imports, finds its maps and runs
   its command line; its dependencies are lent from this venv, as a full wheelhouse of them
   is over 1 GB (docs/install.md measures one).
4. A small real closure (tqdm) from the index: on win_amd64 it holds colorama (a marker pip
   would have read for Linux), here it installs into the fresh venv from the folder alone.
   Needs the package index (skipped, with the reason, without it).

Measured: 27 s of tests, 44 s with pytest's start (2 cores shared with a training job): one
wheel build, two pip downloads, one venv without pip.
"""

import os
import subprocess
import sys
import sysconfig
import urllib.request
import venv
import zipfile
from pathlib import Path

import pytest

from explore_kit.cli import main
from explore_kit.course import wheelhouse as wh


def test_an_unknown_platform_tag_is_refused_in_one_sentence(tmp_path, capsys):
    assert main(["wheelhouse", "--platform", "win64", "--out", str(tmp_path / "w")]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("explore-kit wheelhouse: unknown platform tag 'win64'"), err
    assert "win_amd64" in err and err.count(". ") == 0
    assert not (tmp_path / "w").exists()


def test_a_folder_with_files_is_refused_and_left_as_it_was(tmp_path, capsys):
    (tmp_path / "mine.txt").write_text("the instructor's notes")
    assert main(["wheelhouse", "--platform", "win_amd64", "--out", str(tmp_path)]) == 2
    assert "is not empty" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]
    assert (tmp_path / "mine.txt").read_text() == "the instructor's notes"
    (tmp_path / "file").write_text("")
    with pytest.raises(ValueError, match="is a file"):
        wh.check_out(tmp_path / "file")


def test_markers_are_read_for_the_target_platform():
    kit = wh.Wheel(Path("kit.whl"), "explore-kit", "0.1.0", (
        'pybullet>=3.2.6; platform_system == "Linux" and platform_machine == "x86_64"',
        'tqdm>=4', 'jupyterlab>=4; extra == "lab"'))
    tqdm = wh.Wheel(Path("tqdm.whl"), "tqdm", "4.70.2", ('colorama; platform_system == "Windows"',))
    wheels = {"explore-kit": kit, "tqdm": tqdm}
    for tag, expect in [("win_amd64", {"colorama", "jupyterlab"}),
                        ("manylinux_2_28_x86_64", {"pybullet", "jupyterlab"}),
                        ("manylinux_2_28_aarch64", {"jupyterlab"}),
                        ("macosx_14_0_arm64", {"jupyterlab"})]:
        reached, missing = wh.needed(wheels, ["explore_kit[lab]"], wh.marker_environment(tag, "3.11"))
        assert reached == ["explore-kit", "tqdm"]
        assert {m.split(">")[0] for m in missing} == expect, tag
    assert wh.needed(wheels, ["explore_kit"], wh.marker_environment("win_amd64", "3.11"))[1] == ["colorama"]
    assert wh.needed(wheels, ["tqdm>=5"], wh.marker_environment("win_amd64", "3.11"))[1] == ["tqdm>=5"]
    tags = wh.pip_platforms("manylinux_2_28_x86_64")
    assert tags[0] == "manylinux_2_28_x86_64" and "manylinux_2_17_x86_64" in tags and tags[-1] == "manylinux2014_x86_64"
    assert wh.pip_platforms("win_amd64") == ["win_amd64"]
    assert wh.check_platform(wh.this_platform())


@pytest.fixture(scope="module")
def fresh_venv(tmp_path_factory) -> Path:
    """A new venv with nothing in it, not even pip (this venv's pip installs into it with
    --python, which saves ensurepip's 5 to 40 s): its python."""
    root = tmp_path_factory.mktemp("venv")
    venv.EnvBuilder(with_pip=False).create(root)
    return root / ("Scripts/python.exe" if sys.platform == "win32" else "bin/python")


def run(program: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """`program ARGS` with no package index and none of this machine's pip configuration."""
    result = subprocess.run([str(program), *args], capture_output=True, text=True, cwd=cwd, timeout=300,
                            env={"PATH": str(Path(program).parent), "HOME": str(cwd), "PIP_NO_INDEX": "1",
                                 "PIP_CONFIG_FILE": os.devnull, "PIP_DISABLE_PIP_VERSION_CHECK": "1"})
    assert result.returncode == 0, f"{args}:\n{result.stdout[-2000:]}\n{result.stderr[-3000:]}"
    return result


def pip_install(python: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """`pip install ARGS` into the venv of `python`, with --no-index."""
    return run(Path(sys.executable), "-m", "pip", "--python", str(python), "install", "--no-index",
               *args, cwd=cwd)


def test_the_kit_installs_from_its_wheelhouse_with_no_index(fresh_venv, tmp_path):
    made = wh.build_wheelhouse(wh.this_platform(), tmp_path / "house", with_dependencies=False)
    wheel = next(made.out.glob("explore_kit-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for data in ("explore_kit/assets/", "explore_kit/maps/map2.yaml", "explore_kit/maps/real/"):
        assert any(n.startswith(data) for n in names), f"{data} is not in the wheel"
    assert {p.name for p in made.out.iterdir()} == {wheel.name, "README.txt", "requirements.txt"}
    assert "--no-index --find-links" in (made.out / "README.txt").read_text()

    pip_install(fresh_venv, "--find-links", str(made.out), "--no-deps", "explore_kit", cwd=tmp_path)
    site = Path(run(fresh_venv, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])",
                    cwd=tmp_path).stdout.strip())
    # The dependencies, lent from this venv after the kit's own site-packages (a .pth line).
    (site / "zz_lent_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    out = run(fresh_venv, "-c", "import explore_kit, explore_kit.cli; from explore_kit import load_map; "
              "print(explore_kit.__file__); print(load_map('map2').name)", cwd=tmp_path).stdout.split("\n")
    assert out[0].startswith(str(site)), f"imported {out[0]}, not the installed copy in {site}"
    assert out[1] == "Map-2"
    script = fresh_venv.parent / ("explore-kit.exe" if sys.platform == "win32" else "explore-kit")
    assert "--kit-only" in run(script, "wheelhouse", "--help", cwd=tmp_path).stdout


def index_reachable() -> bool:
    try:
        urllib.request.urlopen("https://pypi.org/simple/tqdm/", timeout=15).close()
        return True
    except OSError:
        return False


def test_a_closure_from_the_index_follows_the_target_markers_and_installs_offline(fresh_venv, tmp_path):
    if not index_reachable():
        pytest.skip("the package index is unreachable: a wheelhouse of real packages needs it")
    windows = wh.build_wheelhouse("win_amd64", tmp_path / "win", requirements=["tqdm"])
    assert {p.name.split("-")[0] for p in windows.out.glob("*.whl")} == {"tqdm", "colorama"}
    here = wh.build_wheelhouse(wh.this_platform(), tmp_path / "here", requirements=["tqdm"])
    if sys.platform != "win32":
        assert {p.name.split("-")[0] for p in here.out.glob("*.whl")} == {"tqdm"}
    pip_install(fresh_venv, "--find-links", str(here.out), "-r", str(here.out / "requirements.txt"),
                cwd=tmp_path)
    run(fresh_venv, "-c", "import tqdm", cwd=tmp_path)
