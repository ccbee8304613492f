"""The closed loop on the paper's scenarios and on random teams."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover import SimulationConfig, load_scenario, simulate, simulate_world
from terracover.metrics import summarize


@pytest.fixture(scope="module", params=["paper-exp1", "paper-exp2"])
def paper_run(request):
    sc = load_scenario(request.param)
    return sc, simulate(sc)


def test_the_front_door_runs_a_scenario_as_terracover_run_does(paper_run):
    """The step counts of `terracover reproduce`'s table (capable cells): the same gain,
    dynamics, filter and partition as the CLI, with nothing unpacked by hand."""
    sc, result = paper_run
    assert result.steps == {"paper-exp1": 958, "paper-exp2": 241}[sc.name]
    assert result.converged and result.definition == "capable"
    assert np.abs(result.u).max() > 0


def test_paper_runs_converge(paper_run):
    sc, result = paper_run
    assert result.converged
    assert result.steps < sc.simulation.steps
    gap = np.linalg.norm(result.final.positions - result.final.centroid, axis=1)
    assert gap.max() < sc.simulation.tolerance


def test_paper_runs_keep_every_robot_in_its_domain_at_every_sample(paper_run):
    _, result = paper_run
    world = result.world
    for i in range(result.n):
        geom = world.domains[int(result.access[i])].geometry
        d = shapely.distance(geom, shapely.points(result.positions[:, i]))
        assert d.max() <= world.locate_tolerance, f"robot {i} left its domain by {d.max()}"
    assert np.all(result.h >= 0.0)
    summary = summarize(result)
    assert summary.stayed(world.locate_tolerance).all()
    assert summary.fallbacks == 0


def test_capable_cost_never_rises(paper_run):
    _, result = paper_run
    cost = result.cost["capable"]
    assert np.all(np.diff(cost) <= 1e-12 * cost[0])
    assert cost[-1] < 0.5 * cost[0]


def test_both_costs_recorded(paper_run):
    _, result = paper_run
    assert set(result.cost) == {"capable", "paper"}
    assert result.cost["capable"].shape == result.times.shape
    np.testing.assert_array_equal(result.cost_samples["capable"], result.samples)
    # the other definition every other_every samples, and always at the first and the last
    every = result.config.other_every
    want = sorted({*range(0, result.steps + 1, every), result.steps})
    assert result.cost_samples["paper"].tolist() == want
    assert result.cost["paper"].shape == result.unassigned["paper"].shape == (len(want),)
    assert result.robot_cost["paper"].shape == (len(want), result.n)
    # Under the paper's cells some accessible mass is owned by nobody, so its cost is lower.
    assert np.all(result.unassigned["capable"] < 1e-9)
    assert np.all(result.unassigned["paper"] > 0.01)
    at = result.cost_samples["paper"]
    assert np.all(result.cost["paper"] < result.cost["capable"][at])


def test_run_is_deterministic():
    sc = load_scenario("paper-exp2")
    cfg = dataclasses.replace(sc.simulation, steps=40)
    a = simulate_world(
        sc.world, sc.species_of_team, sc.positions, config=cfg, filter_config=sc.filter
    )
    b = simulate_world(
        sc.world, sc.species_of_team, sc.positions, config=cfg, filter_config=sc.filter
    )
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.cost["capable"], b.cost["capable"])


def random_team(world, rng, n_rabbits, n_turtles):
    species, pts = [], []
    rabbit_domains = [d for d in world.domains if d.species == "rabbit"]
    turtle = next(d for d in world.domains if d.species == "turtle")
    for k in range(n_rabbits + n_turtles):
        domain = rabbit_domains[k % len(rabbit_domains)] if k < n_rabbits else turtle
        geom = domain.geometry
        xmin, ymin, xmax, ymax = geom.bounds
        while True:
            p = rng.uniform([xmin, ymin], [xmax, ymax])
            if shapely.contains_xy(geom, p[0], p[1]):
                break
        species.append("rabbit" if k < n_rabbits else "turtle")
        pts.append(p)
    return species, np.array(pts)


@settings(max_examples=8, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_rabbits=st.integers(1, 6),
    n_turtles=st.integers(0, 4),
    definition=st.sampled_from(["capable", "paper"]),
    gain=st.floats(0.5, 8.0),
)
def test_random_teams_stay_safe(seed, n_rabbits, n_turtles, definition, gain):
    sc = load_scenario("paper-exp2")
    rng = np.random.default_rng(seed)
    species, p = random_team(sc.world, rng, n_rabbits, n_turtles)
    cfg = SimulationConfig(steps=80, definition=definition, record_both=False)
    result = simulate_world(sc.world, species, p, gain=gain, config=cfg, filter_config=sc.filter)
    assert np.all(result.h >= 0.0)
    summary = summarize(result)
    assert summary.stayed(sc.world.locate_tolerance).all()
    a = sc.world.arena
    xy = result.positions
    assert xy[..., 0].min() >= a.xmin and xy[..., 0].max() <= a.xmax
    assert xy[..., 1].min() >= a.ymin and xy[..., 1].max() <= a.ymax
    if definition == "capable":
        rises = np.diff(result.cost["capable"])
        quiet = ~result.intervened.any(axis=1)
        assert np.all(rises[quiet] <= 1e-10)


@pytest.mark.parametrize(
    ("settings_", "want"),
    [
        ({"simulation.other_every": 7}, [0, 7, 14, 20]),
        ({"simulation.other_every": 1}, list(range(21))),
        ({"simulation.record_both": False}, [0, 20]),
        ({"simulation.record_both": False, "simulation.other_every": 3}, [0, 20]),
    ],
)
def test_the_other_definition_is_recorded_at_the_chosen_samples(settings_, want):
    """Every other_every samples with record_both, always at the first and the last; each
    value is the other partition of the robots at that sample."""
    from terracover.partition import make_partitioner

    sc = load_scenario("paper-exp2").with_settings(settings_)
    result = simulate(sc, steps=20)
    assert result.cost_samples["paper"].tolist() == want
    assert result.cost_times("paper") == pytest.approx(0.033 * np.array(want))
    paper = make_partitioner(sc.world, "exact", "paper")
    for row, k in enumerate(want):
        part = paper(result.positions[k], result.access)
        assert result.cost["paper"][row] == part.total_cost
        assert result.unassigned["paper"][row] == part.unassigned_mass
        np.testing.assert_array_equal(result.robot_cost["paper"][row], part.cost)
    # the summary always holds both definitions at the first and the last sample
    summary = summarize(result)
    for d in ("capable", "paper"):
        assert summary.initial_cost[d] == result.cost[d][0]
        assert summary.final_cost[d] == result.cost[d][-1]
        assert summary.final_unassigned[d] == result.unassigned[d][-1]


def test_a_run_that_converges_records_the_other_definition_at_its_last_sample():
    sc = load_scenario("paper-exp2").with_settings({"simulation.other_every": 100})
    result = simulate(sc)
    assert result.converged and result.steps == 241
    assert result.cost_samples["paper"].tolist() == [0, 100, 200, 241]


@pytest.mark.parametrize(
    ("keys", "record_both", "every"),
    [("", True, 10), ("  record_both: false\n", False, 10), ("  other_every: 4\n", True, 4)],
)
def test_record_both_and_other_every_are_read_from_a_scenario_file(
    tmp_path, keys, record_both, every
):
    """A file with record_both (as scenario files have had it) still loads; other_every too."""
    from pathlib import Path

    import terracover

    builtin = Path(terracover.__file__).parent / "scenario" / "builtin" / "paper-exp2.yaml"
    text = builtin.read_text()
    assert "simulation:\n" in text and "record_both" not in text
    path = tmp_path / "mine.yaml"
    path.write_text(text.replace("simulation:\n", "simulation:\n" + keys, 1))
    sc = load_scenario(str(path))
    assert (sc.simulation.record_both, sc.simulation.other_every) == (record_both, every)
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("simulation:\n", "simulation:\n  other_every: 0\n", 1))
    with pytest.raises(terracover.ScenarioError, match="other_every"):
        load_scenario(str(bad))


def test_simulate_to_streams_every_sample_and_keeps_within_its_budget():
    """Recorders see every sample in order, whatever the kept Result holds; a kept Result
    holds every s-th sample and the last, in step with other_every."""
    from terracover import Recorder, simulate_to

    class Seen(Recorder):
        def begin(self, run):
            self.run, self.samples, self.ended, self.closed = run, [], None, False

        def record(self, sample):
            self.samples.append((sample.index, sample.last, sorted(sample.cost)))

        def end(self, run):
            self.ended = run

        def close(self):
            self.closed = True

    sc = load_scenario("paper-exp2")
    full = simulate(sc, steps=30)
    seen = Seen()
    kept = simulate_to(sc, [seen], steps=30, keep=10 * 8)  # 80 robot-samples of 310
    assert [k for k, _, _ in seen.samples] == list(range(31))
    assert [last for _, last, _ in seen.samples] == [False] * 30 + [True]
    assert [k for k, _, c in seen.samples if c == ["capable", "paper"]] == [0, 10, 20, 30]
    assert seen.ended.steps == 30 and seen.closed
    assert kept.samples.tolist() == [0, 5, 10, 15, 20, 25, 30]  # stride 4 rounded to 5
    assert kept.steps == 30 and not kept.complete and full.complete
    np.testing.assert_array_equal(kept.positions, full.positions[kept.samples])
    np.testing.assert_array_equal(kept.u, full.u[kept.samples[:-1]])
    np.testing.assert_array_equal(kept.h, full.h[kept.samples])
    np.testing.assert_array_equal(kept.cost["capable"], full.cost["capable"][kept.samples])
    assert kept.cost_samples["paper"].tolist() == [0, 10, 20, 30]
    np.testing.assert_array_equal(kept.cost["paper"], full.cost["paper"])
    # the summary made as the run goes is the one of the whole run
    from terracover.metrics import SummaryRecorder

    live = SummaryRecorder()
    simulate_to(sc, [live], steps=30, keep=80)
    assert _same_summary(live.summary, summarize(full))


def _same_summary(a, b):
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y, f.name
    return True


def test_a_failing_recorder_stops_the_run_and_every_recorder_is_closed():
    from terracover import Recorder, simulate_to

    class Boom(Recorder):
        def record(self, sample):
            if sample.index == 3:
                raise RuntimeError("disk full")

    class Closed(Recorder):
        closed = ended = False

        def end(self, run):
            self.ended = True

        def close(self):
            self.closed = True

    closed = Closed()
    with pytest.raises(RuntimeError, match="disk full"):
        simulate_to(load_scenario("paper-exp2"), [closed, Boom()], steps=10)
    assert closed.closed and not closed.ended
