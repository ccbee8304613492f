"""The command line: output shapes, exit codes, and that nothing is half-written or lost."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from terracover.cli import main

ROOT = Path(__file__).resolve().parents[1]


def run_cli(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_cells_prints_the_partition_as_json(capsys):
    code, out, err = run_cli(["cells", "paper-exp2"], capsys)
    assert code == 0, err
    data = json.loads(out)
    assert data["partition"] == "capable" and data["backend"] == "exact"
    assert data["unassigned_mass"] == pytest.approx(0.0, abs=1e-9)
    assert len(data["robots"]) == 10
    r0 = data["robots"][0]
    assert set(r0) == {"robot", "species", "region", "mass", "centroid", "cost"}
    assert r0["species"] == "rabbit" and r0["region"] == "ground.1"
    assert data["cost"] == pytest.approx(sum(r["cost"] for r in data["robots"]))
    # the numbers are the partition the simulation starts from, not just well-shaped
    from terracover import load_scenario, simulate

    start = simulate(load_scenario("paper-exp2"), steps=0)
    assert data["cost"] == pytest.approx(float(start.cost["capable"][0]), rel=1e-12)
    centroids = [c for r in data["robots"] for c in r["centroid"]]
    assert centroids == pytest.approx(start.final.centroid.ravel().tolist(), rel=1e-12)
    assert [r["mass"] for r in data["robots"]] == pytest.approx(start.final.mass.tolist())


def test_cells_paper_grid_and_team_file(tmp_path, capsys):
    team = tmp_path / "team.csv"
    team.write_text("species,x,y\nrabbit,1.3,0.5\nturtle,0.0,0.0\nrabbit,-1.3,0.0\n")
    code, out, err = run_cli(
        ["cells", "paper-exp2", "--team", str(team), "--partition", "paper", "--backend", "grid"],
        capsys,
    )
    assert code == 0, err
    data = json.loads(out)
    assert (data["partition"], data["backend"]) == ("paper", "grid")
    assert [r["region"] for r in data["robots"]] == ["ground.2", "ground+water", "ground.1"]
    assert data["unassigned_mass"] > 0.01  # the paper's cells leave mass unowned here


def test_robot_on_the_wrong_terrain_names_the_line(tmp_path, capsys):
    team = tmp_path / "team.csv"
    team.write_text("species,x,y\nrabbit,1.3,0.5\nrabbit,0.0,0.0\n")
    code, out, err = run_cli(["cells", "paper-exp2", "--team", str(team)], capsys)
    assert code == 2 and out == ""
    assert err.count("\n") == 1
    assert f"{team}:3: robot 1 (rabbit) at (0, 0) is on terrain 'water'" in err


def test_run_writes_every_file(tmp_path, capsys):
    out_dir = tmp_path / "run"
    code, _, err = run_cli(
        ["run", "paper-exp1", "--out", str(out_dir), "--steps", "15", "--quiet"], capsys
    )
    assert code == 0, err
    names = sorted(p.name for p in out_dir.iterdir())
    assert names == [
        "cost.csv",
        "cost.png",
        "final.png",
        "initial.png",
        "scenario.yaml",
        "summary.json",
        "trajectory.parquet",
        "viewer.json",
    ]
    import pyarrow.parquet as pq

    table = pq.read_table(out_dir / "trajectory.parquet")
    assert table.column_names[:11] == [
        "step", "t", "robot", "species", "x", "y", "ux", "uy", "ux_nominal", "uy_nominal", "h",
    ]  # fmt: skip
    assert table.num_rows == 16 * 10
    assert (out_dir / "cost.csv").read_text().startswith("step,t,cost,")
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["steps"] == 15 and summary["all_stayed_in_domain"] is True
    assert len(summary["robots"]) == 10
    assert {"interventions", "fallbacks"} <= set(summary["filter"])
    # both cell definitions at the first and the last sample, whatever other_every records
    for key in ("initial_cost", "final_cost", "initial_unassigned_mass", "final_unassigned_mass"):
        assert set(summary[key]) == {"capable", "paper"}


@pytest.mark.parametrize("fmt", ["csv", "parquet", "none"])
def test_run_writes_the_trajectory_format_asked_for(tmp_path, capsys, fmt):
    from terracover import load_scenario, simulate
    from terracover.io import read_trajectory

    out_dir = tmp_path / "run"
    args = ["run", "paper-exp2", "--out", str(out_dir), "--steps", "12", "--quiet"]
    code, _, err = run_cli([*args, "--no-figures", "--trajectory", fmt], capsys)
    assert code == 0, err
    files = sorted(p.name for p in out_dir.glob("trajectory.*"))
    assert files == ([] if fmt == "none" else [f"trajectory.{fmt}"])
    assert (out_dir / "summary.json").is_file() and (out_dir / "cost.csv").is_file()
    if fmt == "csv":  # the columns of earlier versions' trajectory.csv come first, in order
        header = (out_dir / "trajectory.csv").read_text().splitlines()[0]
        assert header.startswith("step,t,robot,species,x,y,ux,uy,ux_nominal,uy_nominal,h,")
    if fmt != "none":
        back = read_trajectory(out_dir / f"trajectory.{fmt}")
        want = simulate(load_scenario("paper-exp2"), steps=12)
        np.testing.assert_array_equal(back["positions"], want.positions)
        np.testing.assert_array_equal(back["u"], want.u)


def test_run_help_names_the_trajectory_formats(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "--trajectory {parquet,csv,none}" in out and "parquet (trajectory.parquet" in out


def test_run_refuses_a_non_empty_folder_and_keeps_it(tmp_path, capsys):
    out_dir = tmp_path / "keep"
    out_dir.mkdir()
    (out_dir / "precious.txt").write_text("mine")
    code, _, err = run_cli(
        ["run", "paper-exp1", "--out", str(out_dir), "--steps", "2", "--quiet", "--no-figures"],
        capsys,
    )
    assert code == 2 and "not empty" in err and "--force" in err
    assert (out_dir / "precious.txt").read_text() == "mine"
    code, _, err = run_cli(
        [
            "run",
            "paper-exp1",
            "--out",
            str(out_dir),
            "--steps",
            "2",
            "--quiet",
            "--no-figures",
            "--force",
        ],
        capsys,
    )
    assert code == 0, err
    assert not (out_dir / "precious.txt").exists()
    assert (out_dir / "summary.json").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["keep"]  # no stray staging folders


@pytest.mark.parametrize(
    ("fault", "exit_code"), [(KeyboardInterrupt, 130), (OSError(28, "No space left"), 2)]
)
@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_a_run_failing_while_it_streams_leaves_nothing(
    tmp_path, capsys, monkeypatch, fault, exit_code, fmt
):
    """Ctrl-C or a full disk in the middle of the run, after chunks of the trajectory and lines
    of cost.csv were written into the stage: no output folder, no stray stage, old untouched."""
    import terracover.jobs as jobs
    from terracover.io.results import ResultsWriter

    seen = []

    class Failing(ResultsWriter):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **{**kwargs, "chunk_rows": 20})  # a chunk every 2 samples

        def record(self, sample):
            super().record(sample)
            if sample.index == 5:
                seen.extend(p.name for p in self.folder.iterdir())
                if isinstance(fault, OSError):
                    from terracover.io.results import _write_error

                    raise _write_error(self.folder / "cost.csv", fault)
                raise fault

    monkeypatch.setattr(jobs, "ResultsWriter", Failing)
    out_dir = tmp_path / "new"
    args = ["run", "paper-exp2", "--out", str(out_dir), "--steps", "20", "--quiet"]
    code, _, err = run_cli([*args, "--trajectory", fmt], capsys)
    assert code == exit_code, err
    assert sorted(seen) == ["cost.csv", f"trajectory.{fmt}"]  # half-written, in the stage
    assert list(tmp_path.iterdir()) == []
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "precious.txt").write_text("mine")
    code, _, err = run_cli([*args, "--trajectory", fmt, "--out", str(keep), "--force"], capsys)
    assert code == exit_code, err
    assert [p.name for p in tmp_path.iterdir()] == ["keep"]
    assert [p.name for p in keep.iterdir()] == ["precious.txt"]


def test_bad_scenario_gives_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nterrains: [}\n")
    code, out, err = run_cli(["check", str(bad)], capsys)
    assert code == 2 and out == ""
    assert err.startswith(f"terracover: error: {bad}:2:") and err.count("\n") == 1


def test_unknown_scenario_name(capsys):
    code, _, err = run_cli(["check", "paper-exp3"], capsys)
    assert code == 2 and "not a built-in scenario (" in err
    assert "paper-exp1, paper-exp1-robotarium, paper-exp2" in err


def test_check_summarises_the_world(capsys):
    code, out, _ = run_cli(["check", "paper-exp2"], capsys)
    assert code == 0
    assert "ground.1" in out and "ground.2" in out and "3 x rabbit in ground.1" in out


def test_reproduce_small(tmp_path, capsys):
    """The README's main job, at small settings."""
    out_dir = tmp_path / "results"
    code, _, err = run_cli(
        ["reproduce", "--out", str(out_dir), "--steps", "10", "--quiet", "--no-animation"], capsys
    )
    assert code == 0, err
    report = (out_dir / "report.md").read_text()
    for exp in ("paper-exp1", "paper-exp2"):
        for d in ("capable", "paper"):
            assert f"| {exp} | {d} | 10 |" in report
            assert (out_dir / exp / d / "final.png").stat().st_size > 1000
    rows = json.loads((out_dir / "report.json").read_text())
    assert len(rows) == 5 and all(r["all_stayed_in_domain"] for r in rows)
    assert "| paper-exp2-water | capable | 10 |" in report


def test_console_script_entry_point():
    """``python -m terracover.cli`` works as the installed ``terracover`` command does."""
    proc = subprocess.run(
        [sys.executable, "-m", "terracover.cli", "--version"],
        capture_output=True,
        text=True,
        check=False,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT / "src"), "PATH": ""},
    )
    assert proc.returncode == 0 and proc.stdout.startswith("terracover ")


def test_help_lists_builtins_examples_and_the_team_columns(capsys):
    from terracover.scenario.load import builtin_names

    with pytest.raises(SystemExit):
        main(["--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "examples: terracover check paper-exp2" in out
    assert "built-in scenarios (a name instead of a file): " + ", ".join(builtin_names()) in out
    assert "optional columns gain (1/s" in out and "heading (rad" in out


def test_run_help_shows_every_default(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "cell definition (default: the scenario's simulation.partition)" in out
    assert "geometry backend (default: the scenario's simulation.backend)" in out
    assert "(default: the scenario's simulation.steps)" in out
    assert "optional gain (1/s) and heading (rad, unicycles) columns" in out


def test_a_misspelt_builtin_gets_did_you_mean(capsys):
    code, _, err = run_cli(["check", "paper-exp3"], capsys)
    assert code == 2 and err.rstrip().endswith("; did you mean 'paper-exp2'?")
    code, _, err = run_cli(["check", "rivr.yaml"], capsys)
    assert code == 2 and err.rstrip().endswith("; did you mean 'river'?")


class _Terminal:
    """A stderr that says it is a terminal, as a user's is, and keeps what was written."""

    def __init__(self) -> None:
        import io

        self.buffer = io.StringIO()

    def isatty(self) -> bool:
        return True

    def write(self, text: str) -> int:
        return self.buffer.write(text)

    def flush(self) -> None:
        pass


def test_progress_bar_of_a_converged_run_ends_full_before_the_summary(tmp_path, monkeypatch):
    """paper-exp2 converges at step 241 of 1500: the bar ends at 241/241, not at 16%."""
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    code = main(["run", "paper-exp2", "--out", str(tmp_path / "o"), "--no-figures"])
    text = term.buffer.getvalue()
    assert code == 0, text
    # First the compiled kernels' own bar (ten robots: the quadrature's stage), then the run's.
    kernels, rest = text.split("paper-exp2: setting up (world, partition, safety filter)...\n", 1)
    assert "compiled kernels" in kernels and "1/1" in kernels, kernels
    last_bar = rest.split("\r")[-1]
    bar, summary = last_bar.split("\n", 1)
    assert "100%" in bar and "241/241" in bar and "converged" in bar, bar
    assert summary.startswith("paper-exp2: 241 steps, converged, final cost ")
