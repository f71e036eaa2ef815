"""Population training gives every run the files it gets trained alone, byte for byte."""

from dataclasses import replace

import pytest
import torch

from explore_kit.learn.fast import flat_nets as fastnets
from explore_kit.config import AgentConfig, EnvConfig, paper, quick
from explore_kit.learn.fast.population import Member, Population, train_population
from explore_kit.learn.fast.population_checks import PopulationRun
from explore_kit.store.run_folder import RunFolder
from explore_kit.learn.train import train

POLICIES = ("best.pt", "best_paper.pt", "last.pt")


def tiny(episodes=4, **agent):
    """A few short episodes (as tests/test_train.py): a batch fills and updates run, one
    validation check and one target sync happen."""
    config = quick()
    return replace(config, episodes=episodes, eval_episodes=2, env=EnvConfig(max_steps=40),
                   validation_every=3, validation_starts=1,
                   agent=replace(config.agent, target_sync_episodes=2, **agent))


def without_wall_time(path):
    """A CSV's lines without their last column (wall_s), the one allowed to differ."""
    return [line.rsplit(",", 1)[0] for line in path.read_text().splitlines()]


def exact(rows):
    """Log rows as text, all columns but wall_s: equal only if every bit is (NaN too)."""
    return [{k: repr(v) for k, v in row.items() if k != "wall_s"} for row in rows]


def assert_same_run_folders(alone, together):
    """log.csv and validation.csv but wall_s, the policies byte for byte, config.json but the
    folder's own path; no checkpoint left."""
    for name in ("log.csv", "validation.csv"):
        assert without_wall_time(alone / name) == without_wall_time(together / name), name
    for name in POLICIES:
        assert (alone / name).read_bytes() == (together / name).read_bytes(), name
    config = (together / "config.json").read_text().replace(str(together), str(alone))
    assert config == (alone / "config.json").read_text()
    assert not (together / "checkpoint.pt").exists()


def test_a_mixed_population_writes_what_each_run_writes_alone(tmp_path):
    # Different episode lengths: runs end episodes on different ticks; seed 2 runs fewer
    # episodes, so it leaves early and the stacks shrink.
    runs = [("curiosity", 0, tmp_path / "pop" / "c0", None),
            ("extrinsic", 1, tmp_path / "pop" / "e1", None),
            ("curiosity", 2, tmp_path / "pop" / "c2", tiny(episodes=3))]
    rows = train_population(tiny(), runs=runs)
    for (reward, seed, folder, config), got in zip(runs, rows):
        alone = train(config or tiny(), reward=reward, seed=seed, out_dir=tmp_path / "alone" / folder.name,
                      progress=False)
        assert exact(got) == exact(alone)
        assert_same_run_folders(tmp_path / "alone" / folder.name, folder)


def test_every_study_arm_trains_in_one_population_as_it_trains_alone(tmp_path):
    """The study's arms beside each other: normalised rewards, RND and ICM (their modules
    alone, their Q-networks stacked), the coverage reward, and both alone kinds together."""
    from explore_kit.experiments.study import ARMS

    runs = [(ARMS[arm].reward, seed, tmp_path / "pop" / f"{arm}{seed}", ARMS[arm].config(tiny(), value))
            for arm, value, seed in (("rnd", 10.0, 0), ("icm", 100.0, 1), ("extrinsic", None, 2),
                                     ("curiosity-normalised", 10.0, 3), ("coverage", 1.0, 4),
                                     ("curiosity", 100.0, 5), ("rnd", 1.0, 6))]
    runs.append(("curiosity+coverage", 7, tmp_path / "pop" / "both7", tiny()))
    rows = train_population(tiny(), runs=runs)
    for (reward, seed, folder, config), got in zip(runs, rows):
        alone = train(config, reward=reward, seed=seed, out_dir=tmp_path / "alone" / folder.name,
                      progress=False)
        assert exact(got) == exact(alone), folder.name
        assert_same_run_folders(tmp_path / "alone" / folder.name, folder)


def test_a_dqn_target_population_writes_what_each_run_writes_alone(tmp_path):
    """AgentConfig.target "dqn" (Eq. 6): the population's members equal train() alone."""
    config = tiny(target="dqn")
    runs = [("curiosity", 0, tmp_path / "pop" / "c0"), ("extrinsic", 1, tmp_path / "pop" / "e1")]
    rows = train_population(config, runs=runs)
    for (reward, seed, folder), got in zip(runs, rows):
        alone = train(config, reward=reward, seed=seed, out_dir=tmp_path / "alone" / folder.name,
                      progress=False)
        assert exact(got) == exact(alone)
        assert_same_run_folders(tmp_path / "alone" / folder.name, folder)
    # And the target matters: the double DQN run of the same seed logs other losses.
    double = train(tiny(), reward="extrinsic", seed=1, progress=False)
    assert exact(double) != exact(rows[1])


def cut_after(monkeypatch, episodes):
    """Ctrl-C right after the checkpoint of episode `episodes` - 1 is written."""
    written = []
    save = RunFolder.save_checkpoint

    def save_then_stop(self, *args, **kwargs):
        save(self, *args, **kwargs)
        written.append(self.path)
        if len(written) == episodes:
            raise KeyboardInterrupt

    monkeypatch.setattr(RunFolder, "save_checkpoint", save_then_stop)


def test_a_population_of_one_is_train_and_resumes_either_way(tmp_path, monkeypatch):
    """K = 1 (and the mse loss, the other td_loss branch): the population's folder equals
    train()'s; a run cut in train() goes on in a population and the other way round."""
    config = tiny(loss="mse")
    train(config, reward="curiosity", seed=5, out_dir=tmp_path / "alone", progress=False)
    train_population(config, runs=[("curiosity", 5, tmp_path / "population")])
    assert_same_run_folders(tmp_path / "alone", tmp_path / "population")
    # A complete folder is left as it is by a population resumed.
    assert train_population(config, runs=[("curiosity", 5, tmp_path / "population")],
                            resume=True) == [[]]
    assert_same_run_folders(tmp_path / "alone", tmp_path / "population")

    with monkeypatch.context() as patch:
        cut_after(patch, 2)
        with pytest.raises(KeyboardInterrupt):
            train(config, reward="curiosity", seed=5, out_dir=tmp_path / "cut_alone", progress=False)
        cut_after(patch, 2)
        with pytest.raises(KeyboardInterrupt):
            train_population(config, runs=[("curiosity", 5, tmp_path / "cut_in_population"),
                                           ("extrinsic", 7, None)])
    for name in ("checkpoint.pt", "replay.npy"):  # the same state after 2 episodes
        assert ((tmp_path / "cut_alone" / name).read_bytes()
                == (tmp_path / "cut_in_population" / name).read_bytes()), name
    # Beside a fresh run: it learns alone until its memory holds a batch, then both learn
    # batched with different Adam step counts.
    rows = train_population(config, runs=[("curiosity", 5, tmp_path / "cut_alone"),
                                          ("extrinsic", 7, None)], resume=True)
    assert [r["episode"] for r in rows[0]] == [2, 3]
    assert exact(rows[1]) == exact(train(config, reward="extrinsic", seed=7, progress=False))
    train(config, reward="curiosity", seed=5, out_dir=tmp_path / "cut_in_population",
          resume=True, progress=False)
    for folder in ("cut_alone", "cut_in_population"):
        assert_same_run_folders(tmp_path / "alone", tmp_path / folder)


@pytest.mark.parametrize("change, words", [
    (lambda c: replace(c, agent=replace(c.agent, batch_size=32)), "agent.batch_size"),
    (lambda c: replace(c, env=replace(c.env, n_beams=100)), "n_beams"),
    (lambda c: replace(c, curiosity=replace(c.curiosity, hidden_sizes=(32, 32))), "curiosity.hidden_sizes"),
    (lambda c: replace(c, agent=replace(c.agent, backend="torch")), "backend 'torch'"),
    (lambda c: replace(c, memory=2), "does not implement memory 2"),
    (lambda c: replace(c, curiosity=replace(c.curiosity, relabel=True)), "does not implement curiosity.relabel True"),
    (lambda c: replace(c, agent=replace(c.agent, target="dqn")), "must agree on agent.target"),
])
def test_runs_that_cannot_share_a_stack_are_refused_before_training(tmp_path, change, words):
    runs = [("curiosity", 0, tmp_path / "a", None), ("curiosity", 1, tmp_path / "b", change(tiny()))]
    with pytest.raises(ValueError, match=words):
        train_population(tiny(), runs=runs)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_stacked_ops_give_each_nets_own_bits():
    """StackedMLP and StackedAdam against each FlatMLP's activations, backward and Adam."""
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)
    generator = torch.Generator().manual_seed(0)
    nets = [fastnets.FlatMLP((201, 64, 64, 200)) for _ in range(3)]
    for net in nets:
        net.flat_params.normal_(0, 0.1, generator=generator)
    alone = [fastnets.FlatMLP.copy_of(net) for net in nets]
    adams = [fastnets.Adam(n.flat_params, n.flat_grads, 0.002) for n in alone]
    stack = fastnets.StackedMLP(nets)
    stacked_adam = fastnets.StackedAdam([fastnets.Adam(n.flat_params, n.flat_grads, 0.002)
                                         for n in nets], stack)
    for _ in range(3):
        x = torch.rand(3, 64, 201, generator=generator)
        grad = torch.randn(3, 64, 200, generator=generator)
        stack.backward(stack.activations(x), grad)
        stacked_adam.step()
        for k, (net, adam) in enumerate(zip(alone, adams)):
            net.backward(net.activations(x[k]), grad[k])
            adam.step()
    for net, own in zip(nets, alone):
        assert torch.equal(net.flat_params, own.flat_params)
        assert all(torch.equal(a, b) for a, b in zip(net.state_dict().values(), own.state_dict().values()))


def test_measure_population_speed_reports_every_figure():
    from explore_kit.learn.fast.population_speed import measure_population_speed

    speeds = measure_population_speed(k=2, reward="curiosity", seconds=0.1, rounds=1)
    for key in ("population_steps_per_s_per_core", "single_run_steps_per_s",
                "env_alone_steps_per_s", "ratio_median"):
        assert speeds[key] > 0, key
    assert speeds["k"] == 2 and len(speeds["population_rounds"]) == 1


def test_the_twin_population_splits_its_time_into_parts_and_the_timers_change_no_number():
    from explore_kit.learn.fast.population_speed import PARTS, measure_population_speed, time_parts

    speeds = measure_population_speed(k=2, reward="curiosity", seconds=0.2, rounds=1, sim="twin")
    split = speeds["split"]
    assert speeds["sim"] == "twin" and tuple(split) == PARTS
    assert all(share > 0 for share in split.values()), split
    assert 0.5 < sum(split.values()) <= 1.0, split  # the parts are most of a tick, never more

    # The same two runs ticked with and without the timers: the same transitions and losses.
    def ticked(timed: bool):
        config = replace(paper(), env=replace(paper().env, sim="twin"))
        population = Population([Member(PopulationRun(r, s, None, config), "map1", False, False)
                                 for r, s in (("curiosity", 0), ("extrinsic", 1))])
        spent = time_parts(population) if timed else None
        for _ in range(80):
            population.tick()
        sums = [(m.sums.ret_ext, m.sums.ret_int, list(m.sums.losses_q), float(m.run.buffer.obs[:80].sum()))
                for m in population.members]
        for member in population.members:
            member.close()
        return sums, spent

    plain, _ = ticked(False)
    timed, spent = ticked(True)
    assert plain == timed and spent["updates"] > 0


def test_update_flop_count_by_hand_and_the_ceiling_is_the_rate_over_the_update_share():
    from explore_kit.learn.fast.population_speed import measure_population_speed, update_flop_per_step

    # Q net 4 -> 3 -> 2, batch 10, Eq. 7: forwards 2 x (12 + 6) over next scans, forward and
    # backward over the scans 18 + 18 + 6 (no input gradient of the first layer): 78 MACs.
    assert update_flop_per_step((4, 3, 2), 10, "double") == 2 * 10 * 78
    assert update_flop_per_step((4, 3, 2), 10, "dqn") == 2 * 10 * 60
    # A forward model 5 -> 2 -> 4 adds 18 + 18 + 8 MACs.
    assert update_flop_per_step((4, 3, 2), 10, "double", (5, 2, 4)) == 2 * 10 * (78 + 44)
    speeds = measure_population_speed(k=2, reward="curiosity", seconds=0.2, rounds=1, sim="twin")
    ceiling = speeds["population_steps_per_s_per_core"] / speeds["split"]["updates"]
    assert speeds["updates_ceiling_steps_per_s_per_core"] == pytest.approx(ceiling)
    assert ceiling > speeds["population_steps_per_s_per_core"] and speeds["sgemm_gflop_per_s"] > 0
    assert speeds["update_gflop_per_s"] == pytest.approx(speeds["update_flop_per_step"] * ceiling / 1e9)


def test_a_population_with_a_step_budget_writes_what_train_alone_writes(tmp_path, monkeypatch):
    """TrainConfig.total_steps and epsilon over env steps: members whose episodes end at other
    ticks each stop at exactly the budget, their last episode cut, as train() cuts it; a
    population cut mid-budget resumes in train() to the same folder."""
    config = replace(tiny(episodes=100, epsilon_decay_steps=50), total_steps=130,
                     env=EnvConfig(sim="twin", max_steps=40))
    runs = [("curiosity", 0, tmp_path / "pop" / "c0"), ("extrinsic", 1, tmp_path / "pop" / "e1")]
    rows = train_population(config, runs=runs)
    assert [sum(r["steps"] for r in got) for got in rows] == [130, 130]
    assert len(rows[0]) != len(rows[1])
    for (reward, seed, folder), got in zip(runs, rows):
        alone = train(config, reward=reward, seed=seed, out_dir=tmp_path / "alone" / folder.name,
                      progress=False)
        assert exact(got) == exact(alone)
        assert_same_run_folders(tmp_path / "alone" / folder.name, folder)
    with monkeypatch.context() as patch:
        cut_after(patch, 2)
        with pytest.raises(KeyboardInterrupt):
            train_population(config, runs=[("curiosity", 0, tmp_path / "cut")])
    train(config, reward="curiosity", seed=0, out_dir=tmp_path / "cut", resume=True, progress=False)
    assert_same_run_folders(tmp_path / "alone" / "c0", tmp_path / "cut")
