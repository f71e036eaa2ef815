"""store.manifest: which saved results this machine can rerun bit for bit."""

import json

from explore_kit.store.manifest import (CPU_KEYS, NOT_RECORDED, VERSION_KEYS, cpu_platform,
                                        package_versions, versions_differ)


def write(folder, **manifest):
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return folder


def test_a_manifest_made_here_differs_in_nothing(tmp_path):
    write(tmp_path, versions=package_versions(), cpu=cpu_platform())
    assert versions_differ(tmp_path) == {}


def test_another_cpu_capability_is_a_difference(tmp_path):
    other = {**cpu_platform(), "torch_cpu_capability": "NO_SUCH_ISA"}
    write(tmp_path, versions=package_versions(), cpu=other)
    assert versions_differ(tmp_path) == {
        "torch_cpu_capability": ("NO_SUCH_ISA", cpu_platform()["torch_cpu_capability"])}


def test_a_manifest_without_its_cpu_cannot_claim_the_same_bits(tmp_path):
    write(tmp_path, versions=package_versions())
    differ = versions_differ(tmp_path)
    assert set(differ) == set(CPU_KEYS)
    assert all(saved == NOT_RECORDED for saved, _ in differ.values())


def test_another_package_version_is_a_difference(tmp_path):
    versions = {**package_versions(), "torch": "0.0.1"}
    write(tmp_path, versions=versions, cpu=cpu_platform())
    assert list(versions_differ(tmp_path)) == ["torch"]
    assert "torch" in VERSION_KEYS


def test_no_manifest_no_difference(tmp_path):
    assert versions_differ(tmp_path) == {}


def test_the_command_is_written_as_explore_kit_however_the_cli_was_started(monkeypatch):
    from explore_kit.store.manifest import invocation_command
    for argv0 in ("/venv/bin/explore-kit", "/clone/explore_kit/cli.py"):
        monkeypatch.setattr("sys.argv", [argv0, "study", "--out", "runs/s"])
        assert invocation_command() == "explore-kit study --out runs/s"
    monkeypatch.setattr("sys.argv", ["scripts/over_maps.py", "a.json"])
    assert invocation_command() == "scripts/over_maps.py a.json"
