"""Every command on tiny runs, through the real entry point."""

import json
import subprocess
import sys

import numpy as np
import pytest

from cpgwalk.cli import main

TINY = ["--population", "8", "--generations", "2", "--duration", "0.5"]


def test_evolve_simulate_config(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["evolve", *TINY, "--out", str(out), "--seed", "2"]) == 0
    captured = capsys.readouterr()
    assert str(out) in captured.out and "best fitness" in captured.err
    for name in ("config.toml", "run.json", "history.csv", "best.json", "checkpoint.npz"):
        assert (out / name).exists()
    assert len((out / "history.csv").read_text().splitlines()) == 3
    best = json.loads((out / "best.json").read_text())
    assert best["preset"] == "paper" and len(best["genes"]) == 25 and "cpgwalk_version" in best
    # it ends with the best genome's analysis, printed and in analysis.json, equal to `cpgwalk analyze`'s
    assert "slopes walked" in captured.err and "stance slip" in captured.err
    from cpgwalk import analyze, load_config
    stored = json.loads((out / "analysis.json").read_text())
    again = analyze(np.array(best["genes"]), load_config(overrides={"evaluation.duration": 0.5}), roughness=False)
    assert stored["slopes_walked"] == again.slopes_walked and stored["distance"] == again.distance
    # an existing run directory is never overwritten silently
    assert main(["evolve", *TINY, "--out", str(out)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert main(["evolve", *TINY, "--out", str(out), "--force", "--quiet"]) == 0
    capsys.readouterr()
    csv_path = tmp_path / "traj.csv"
    assert main(["simulate", "--genome", str(out / "best.json"), "--duration", "0.5", "--save", str(csv_path)]) == 0
    text = capsys.readouterr().out
    assert "distance" in text and "step period" in text and "fell" in text
    data = np.genfromtxt(csv_path, delimiter=",", names=True)
    assert data["t"][-1] == pytest.approx(0.5) and "angular_momentum" in data.dtype.names
    npz = tmp_path / "traj.npz"
    assert main(["simulate", "--network", "paper-table", "--preset", "original", "--duration", "0.5",
                 "--terrain", "slope:2", "--save", str(npz)]) == 0
    assert "hip_x" in np.load(npz)
    capsys.readouterr()
    assert main(["config", "show", "--preset", "original", "--set", "ground.mu=0.5"]) == 0
    shown = capsys.readouterr().out
    assert 'preset = "original"' in shown and "mu = 0.5" in shown


def test_terrain_file_and_resume_of_finished_run(tmp_path, capsys):
    terrain = tmp_path / "t.toml"
    terrain.write_text("[terrain]\nfourier_a = [0.002]\nfourier_b = [0.0]\nwavelength = 0.5\nstep_x = [0.3]\n"
                       "step_height = [0.005]\n")
    assert main(["simulate", "--terrain", str(terrain), "--duration", "0.3"]) == 0
    capsys.readouterr()
    out = tmp_path / "r"
    assert main(["evolve", *TINY, "--out", str(out), "--quiet"]) == 0
    assert main(["evolve", "--resume", "--out", str(out), "--quiet"]) == 0  # already finished: nothing to do


@pytest.mark.parametrize("argv, words", [
    (["config", "show", "--set", "body.m=-1"], ["body.m", "-1"]),
    (["config", "show", "--set", "evaluation.dt=0"], ["evaluation.dt"]),
    (["config", "show", "--set", "nonsense"], ["section.key=value"]),
    (["simulate", "--terrain", "slope:steep"], ["slope:DEGREES"]),
    (["simulate", "--genome", "/nonexistent/best.json"], ["does not exist"]),
    (["simulate", "--save", "out.txt", "--duration", "0.1"], [".csv or .npz"]),
    (["evolve", "--resume", "--out", "/nonexistent/run"], ["no checkpoint"]),
    (["evolve", "--population", "1", "--out", "/tmp/never-created-cpgwalk"], ["ga.population"]),
])
def test_bad_input_is_one_line_exit_2(argv, words, capsys, tmp_path):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("cpgwalk: error:")
    for w in words:
        assert w in err
    assert not (tmp_path / "never-created-cpgwalk").exists()


def test_bad_config_leaves_no_run_directory(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["evolve", "--set", "ga.crossover=2", "--out", str(out)]) == 2
    assert not out.exists()


def test_module_entry_point_and_help():
    res = subprocess.run([sys.executable, "-m", "cpgwalk", "evolve", "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "--resume" in res.stdout and "--threads" in res.stdout


@pytest.mark.parametrize("args, field, figure", [
    (["--set", "evaluation.dt=1e-12"], "evaluation.dt = 1e-12", "1e+12 warm-up steps"),
    (["--set", "cpg.warmup=20000"], "cpg.warmup = 20000", "2e+09 warm-up steps"),
    (["--population", "100000000"], "ga.population = 100000000", "GB of memory"),
])
def test_requests_that_cannot_finish_or_fit_are_refused_up_front(tmp_path, args, field, figure):
    """Worked out by hand: 1 s / 1e-12 s = 1e12 warm-up steps; 20000 s / 1e-5 s = 2e9; 1e8 individuals
    at >= 1 kB each are >= 100 GB, more than any machine this suite runs on."""
    out = tmp_path / "run"
    res = subprocess.run([sys.executable, "-m", "cpgwalk", "evolve", "--out", str(out), *args],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and figure in lines[0], res.stderr
    assert not out.exists()


def test_a_long_legal_run_shows_its_work_before_it_starts(tmp_path):
    from cpgwalk import load_config
    from cpgwalk.evolution.budget import describe, estimate_run
    cfg = load_config(overrides={"ga.population": 200, "ga.generations": 30})
    est = estimate_run(cfg, threads=2)
    # by hand: 200 individuals x (1 s + 10 s) / 1e-5 s = 2.2e8 individual-steps a generation
    assert est.steps_per_generation == pytest.approx(2.2e8)
    # at 20 ns per step on 2 threads: 2.2 s a generation, 66 s for 30
    assert est.seconds == pytest.approx(66.0)
    assert "30 generations of 2.2e+08 individual-steps" in describe(est) and "66 s on 2 threads" in describe(est)


@pytest.mark.parametrize("option", ["objective.push_impulse=0.05", "objective.pushes=[[0.05, 0.5], [-0.05, 0.5]]",
                                    "evaluation.score_after=0.3"])
def test_evolve_loads_its_kernels_with_options_a_ten_step_evaluation_cannot_hold(option, tmp_path, capsys):
    # the kernels are loaded before the run on a ten-step evaluation, which these options do not fit in
    out = tmp_path / "run"
    assert main(["evolve", "--population", "8", "--generations", "1", "--duration", "1.0", "--set",
                 "objective.push_time=0.5", "--set", option, "--out", str(out)]) == 0, capsys.readouterr().err
    assert (out / "best.json").exists()
