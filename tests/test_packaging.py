"""The wheel holds every subpackage of the library: pyproject.toml lists them by hand."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_in_the_wheel():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    on_disk = {".".join(p.parent.relative_to(ROOT).parts)
               for p in (ROOT / "explore_kit").rglob("__init__.py")}
    missing = sorted(on_disk - listed)
    assert not missing, f"pyproject.toml's [tool.setuptools] packages lacks {missing}: a wheel would leave them out"
