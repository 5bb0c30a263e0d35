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
