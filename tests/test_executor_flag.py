"""--executor says where reproduce's and study's runs execute (local or ray); --backend, its first
name, still works and means the same (AgentConfig.backend, torch or fast, is another thing)."""

import pytest

from explore_kit import cli


@pytest.mark.parametrize("command", ["reproduce", "study"])
def test_executor_and_its_old_name_backend_set_the_same_option(command):
    parser = cli.build_parser()
    assert parser.parse_args([command]).executor == "local"
    assert parser.parse_args([command, "--executor", "ray"]).executor == "ray"
    assert parser.parse_args([command, "--backend", "ray"]).executor == "ray"
    with pytest.raises(SystemExit):
        parser.parse_args([command, "--executor", "slurm"])
