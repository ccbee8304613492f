"""The benchmarks run on tiny sizes and report what they promise (no timing is checked here)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

# benchmarks/ sits beside src/, outside the package: import it from the repository root.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import density, peer, rings, step


def test_step_benchmark_runs_on_a_tiny_team(capsys):
    rows = step.main(
        ["--sizes", "10", "--repeats", "2", "--warmup", "1", "--rounds", "2", "--no-isolate"]
    )
    out = capsys.readouterr().out
    assert [r["backend"] for r in rows] == ["exact", "grid"]
    for r in rows:
        assert tuple(r) == step.COLUMNS
        assert r["n"] == 10
        assert r["step_ms"] > 0 and r["partition_ms"] > 0 and r["peak_rss_mb"] > 0
        assert r["step_ms"] >= r["partition_ms"]
        assert math.isfinite(r["centroid_err_m"])
        assert r["rounds"] == 2 and r["step_min_ms"] <= r["step_ms"] <= r["step_max_ms"]
    # The default (exact) backend is accurate at the settings it times; the 800 x 500 grid less so.
    assert rows[0]["centroid_err_m"] <= 1e-5
    assert rows[1]["centroid_err_m"] <= 1e-2
    for head in (
        "step (ms) wall (CPU)",
        "partition",
        "filter",
        "peak RSS (MB)",
        "centroid error (m)",
        "step over rounds",
    ):
        assert head in out
    assert "log-log slope" not in out  # one size: no slope


def test_step_profile_prints_where_the_time_went(capsys):
    argv = ["--sizes", "10", "--backends", "exact", "--repeats", "1", "--warmup", "0"]
    (row,) = step.main([*argv, "--no-reference", "--profile", "3"])
    out = capsys.readouterr().out
    assert "profile of 1 steps, exact n=10" in out and "tottime" in out
    assert row["rounds"] == 1 and "one process;" in out


def test_step_rows_are_the_distinct_backend_and_sizes(capsys):
    argv = ["--sizes", "10", "10", "--backends", "exact", "--repeats", "1", "--warmup", "0"]
    rows = step.main([*argv, "--rounds", "1", "--no-reference", "--no-isolate"])
    assert [(r["n"], r["rounds"]) for r in rows] == [(10, 1)]


def test_step_rounds_combine_to_medians():
    base = dict.fromkeys(step.COLUMNS, 1.0) | {"backend": "exact", "n": 10}
    runs = [base | {"step_ms": t, "peak_rss_mb": m} for t, m in ((3.0, 10), (1.0, 30), (2.0, 20))]
    row = step.combine(runs)
    assert row["step_ms"] == 2.0 and (row["step_min_ms"], row["step_max_ms"]) == (1.0, 3.0)
    assert row["peak_rss_mb"] == 30 and row["rounds"] == 3


def test_step_slopes_and_teams():
    rows = [{"backend": "exact", "n": n, "step_ms": 2.0 * n} for n in (10, 100, 1000)]
    assert abs(step.slopes(rows)["exact"] - 1.0) < 1e-12
    world = step.load_scenario(step.SCENARIO).world
    species, p = step.random_team(world, 9, np.random.default_rng(1))
    assert species.count("rabbit") == 4 and species.count("turtle") == 5
    world.locate(species, p)  # every start is valid


def test_peer_benchmark_terracover_half(capsys):
    rows = peer.main(["--sizes", "8", "--repeats", "1", "--warmup", "0", "--no-peer"])
    out = capsys.readouterr().out
    (r,) = rows
    assert set(peer.COLUMNS) <= set(r)
    assert r["n"] == 8 and r["terracover_ms"] > 0
    assert r["terracover_err_m"] < 1e-9  # a box: exact to rounding
    assert r["terracover_grid_err_m"] < 1e-2
    assert math.isnan(r["peer_ms"])
    assert "coverage-control" in out


def test_rings_benchmark_runs_on_a_few_ponds(capsys):
    (row,) = rings.main(["--ponds", "9", "--boxes", "20", "--robots", "20", "--repeats", "1"])
    out = capsys.readouterr().out
    assert row["rings"] == 10 and row["ponds"] == 9  # the arena's ring and one per pond
    assert row["partition_ms"] > 0 and 0 < row["mass"] <= 1.0
    assert "| ponds | ground rings |" in out


def test_user_benchmark_runs_on_a_tiny_team(capsys):
    from benchmarks import user

    args = "--sizes 10 --repeats 2 --warmup 1 --run-robots 6 --short 1 --long 3 --rounds 1"
    args += " --memory-robots 6 --memory-steps 2 4 --writing-robots 6 --writing-steps 3 4"
    out = user.main([*args.split(), "--no-reproduce"])
    text = capsys.readouterr().out
    assert "Controller.step" in text and "terracover run, 6 robots" in text
    (row,) = out["controller"]
    assert row["n"] == 10 and 0 < row["step_ms"] <= row["p90_ms"]
    assert out["run"]["peak_rss_mb"] > 0 and out["reproduce"] is None
    assert [m["steps"] for m in out["memory"]] == [2, 4]
    assert all(m["peak_rss_mb"] > 0 for m in out["memory"])
    assert [w["format"] for w in out["writing"]] == ["parquet", "csv"] * 2
    assert [w["steps"] for w in out["writing"]] == [3, 3, 4, 4]
    assert all(0 < w["share"] < 1 and 0 < w["cpu_share"] < 1 for w in out["writing"])


def test_static_edges_benchmark_runs_both_ways_alike():
    from benchmarks.static_edges import measure

    row = measure(40, 3)
    assert row["kept_ms"] > 0 and row["summed_ms"] > 0
    assert row["position_difference"] < 1e-9  # the kept sums are the same numbers


def test_the_warm_up_compiles_every_kernel_the_steps_use(tmp_path):
    """On an empty numba cache, after ``compile_kernels`` 100 robots' steps compile nothing:
    the warm-up calls each kernel with the argument types the partition uses."""
    from benchmarks.compile import reading

    assert reading(tmp_path / "numba", steps=3)["compiled_in_steps"] == []


def test_density_benchmark_runs(capsys):
    argv = ["--repeats", "1", "--slow-repeats", "1", "--only", "mixture", "raster"]
    rows = density.main([*argv, "--pixels", "8", "5"])
    out = capsys.readouterr().out
    assert [(r["density"], r["backend"]) for r in rows] == [
        ("mixture", "exact"),
        ("raster", "exact"),
        ("mixture", "grid"),
        ("raster", "grid"),
    ]
    for r in rows:
        assert tuple(r) == density.COLUMNS and r["median_ms"] > 0 and r["steps"] == 1
    assert rows[0]["ratio"] == 1.0
    assert "load average" in out and "| raster | exact |" in out
    names = density.densities(density.load_scenario(density.SCENARIO).arena, (8, 5))
    assert sorted(names) == sorted(
        ["mixture", "raster", "bilinear (adaptive)", "bilinear (fixed rule)"]
    )


def test_a_childs_peak_memory_is_its_own_not_its_parents():
    """A child's ru_maxrss starts at its parent's peak on Linux; run_peak reads the child's
    own: a child that allocates nothing reads far below what this test process holds."""
    from benchmarks.peak import run_peak

    held = np.ones(40_000_000)  # 320 MB in this process
    _, small, code, _ = run_peak([sys.executable, "-c", "pass"])
    _, large, _, _ = run_peak([sys.executable, "-c", "x = bytearray(150_000_000)"])
    assert code == 0 and small < 100.0 < 140.0 < large < 300.0
    assert held.sum() == 40_000_000


def test_phases_benchmark_times_the_steps_parts(capsys):
    from benchmarks.phases import main as phases_main

    (row,) = phases_main(["--sizes", "40", "--steps", "3", "--warmup", "1"])
    out = capsys.readouterr().out
    assert "Controller.step" in out and "ring clip" in out
    step_ms, calls = row["phases"]["Controller.step"]
    assert calls == 1.0 and step_ms >= row["phases"]["Partitioner.__call__"][0] > 0.0
    assert row["vertices"]["clip in"] >= row["vertices"]["clip out"] > 0
    assert "Discs.ring_moments" not in row["phases"]  # centralised: no cut to discs


def test_phases_benchmark_times_the_cut_to_discs_with_a_radius(capsys):
    from benchmarks.phases import main as phases_main

    (row,) = phases_main(["--sizes", "40", "--steps", "2", "--warmup", "1", "--radius", "0.3"])
    assert "radius 0.3 m" in capsys.readouterr().out
    ms, calls = row["phases"]["Discs.ring_moments"]
    assert calls == 1.0 and row["phases"]["Partitioner.__call__"][0] >= ms > 0.0
    rings = row["rings"]
    assert rings["against discs"] >= rings["leaving"] > 0  # 40 robots' cells reach beyond 0.15 m


def test_arcs_benchmark_reads_the_rules_error(capsys):
    from benchmarks.arcs import main as arcs_main

    row = arcs_main(["--draws", "20", "--seed", "3"])
    assert row["draws"] == 20.0 and 0.0 < row["worst"] < 1e-9
    assert row["over 1e-13"] >= row["over 2e-12"] >= 0.0
    assert "random arcs" in capsys.readouterr().out
