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


def test_the_public_names_are_importable_from_the_top():
    import explore_kit
    from explore_kit import Curiosity, DDQNAgent, EnvConfig, ExploreEnv, TrainConfig  # noqa: F401
    from explore_kit.learn.agent import DDQNAgent as agent_class
    from explore_kit.learn.curiosity import Curiosity as curiosity_class

    assert DDQNAgent is agent_class and Curiosity is curiosity_class
    assert set(explore_kit.__all__) >= {"ExploreEnv", "DDQNAgent", "Curiosity", "EnvConfig",
                                        "AgentConfig", "CuriosityConfig", "TrainConfig"}
    import gymnasium
    assert gymnasium.registry["ExploreKit-v0"].entry_point == "explore_kit.world.env:ExploreEnv"
