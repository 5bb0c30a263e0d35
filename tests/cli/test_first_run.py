"""The first-run defects: options on top of a run's configuration, one form of GENOME in every
command, one-line errors for every bad value of the MuJoCo flags, MuJoCo's divergence said as
such, and the analysis' kernels compiled beside the evolution."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cpgwalk import load_config, simulate
from cpgwalk.cli import main
from cpgwalk.cpg.genome import load_genome
from cpgwalk.evolution.run import load_run_config

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="module")
def robust_run(tmp_path_factory):
    """A tiny run of a preset with a non-default layout (robust: tilt, 27 genes) and a non-default
    option (mu = 0.8) that only its config.toml knows."""
    out = tmp_path_factory.mktemp("first") / "run"
    assert main(["evolve", "--preset", "robust", "--population", "10", "--generations", "1", "--duration", "0.5",
                 "--set", "ground.mu=0.8", "--set", "incremental.generations=1", "--set", "select.push=0",
                 "--out", str(out), "--quiet",
                 "--no-analysis"]) == 0
    return out


@pytest.mark.parametrize("form", ["dir", "best.json"])
def test_options_apply_on_top_of_the_runs_configuration(robust_run, form, capsys):
    genome = robust_run if form == "dir" else robust_run / "best.json"
    run_cfg = load_run_config(robust_run)
    genes = load_genome(robust_run / "best.json", run_cfg)
    # --duration on the run's configuration: its layout and mu are kept
    expected = simulate(genes, run_cfg.replace(evaluation={"duration": 0.3}), record_every=10)
    capsys.readouterr()
    assert main(["simulate", str(genome), "--duration", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "preset robust" in out and f"fitness      {expected.fitness:.4f} m" in out
    # --set and --terrain as well, against independent simulations of the expected configurations
    shown = _config_shown(genome, ["--set", "evaluation.dt=2e-5", "--terrain", "slope:2"], capsys)
    assert shown["ground"]["mu"] == 0.8 and shown["genome"]["layout"] == "tilt"
    assert shown["evaluation"]["dt"] == 2e-5 and shown["terrain"]["slope"] == 2.0
    sloped = simulate(genes, run_cfg.replace(terrain={"slope": 2.0}, evaluation={"duration": 0.3}))
    assert main(["simulate", str(genome), "--duration", "0.3", "--terrain", "slope:2"]) == 0
    assert f"fitness      {sloped.fitness:.4f} m" in capsys.readouterr().out
    # the analysis too: measured at the run's mu, not the preset's
    assert main(["analyze", str(genome), "--duration", "0.3", "--no-slopes", "--no-stability", "--no-pushes",
                 "--no-roughness", "--json"]) == 0
    analysed = json.loads(capsys.readouterr().out)
    # measured at the fine step, as every gait claim is (the preset searches at 1e-4 s)
    fine = simulate(genes, run_cfg.replace(evaluation={"duration": 0.3, "dt": run_cfg.evaluation.fine_dt}),
                    record_every=100)
    assert run_cfg.evaluation.dt == 1e-4 and analysed["dt"] == run_cfg.evaluation.fine_dt == 1e-5
    assert analysed["preset"] == "robust" and analysed["distance"] == pytest.approx(fine.distance, abs=1e-12)


def _config_shown(genome: Path, extra: list[str], capsys) -> dict:
    """The configuration `analyze GENOME OPTIONS` resolves, as the TOML tables `config show` prints."""
    import tomllib

    from cpgwalk.cli.common import resolve_subject
    from cpgwalk.cli.main import build_parser
    from cpgwalk.config import config_to_toml
    args = build_parser().parse_args(["analyze", str(genome), *extra])
    _, cfg, _ = resolve_subject(args)
    return tomllib.loads(config_to_toml(cfg))


def test_a_preset_given_replaces_the_runs_configuration(robust_run, capsys):
    # the robust run's 27 genes do not fit the paper preset's 25: said in one line, naming the layout
    assert main(["simulate", str(robust_run), "--preset", "paper", "--duration", "0.2"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "layout 'tilt'" in err


def test_a_genome_file_alone_starts_from_the_preset_it_names(robust_run, tmp_path, capsys):
    alone = tmp_path / "elite.json"
    alone.write_text((robust_run / "best.json").read_text())
    assert main(["simulate", str(alone), "--duration", "0.2"]) == 0
    assert "preset robust" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["simulate", "analyze", "gait", "mujoco", "slopes", "network", "animate",
                                     "hardware"])
def test_every_command_takes_genome_as_a_positional_argument(command):
    from cpgwalk.cli.main import build_parser
    args = build_parser().parse_args([command, "runs/x"])
    assert args.genome == "runs/x"


def test_simulate_keeps_genome_as_an_alias(robust_run, capsys):
    assert main(["simulate", "--genome", str(robust_run / "best.json"), "--duration", "0.2"]) == 0
    assert "preset robust" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["simulate", str(robust_run), "--genome", str(robust_run / "best.json")])


@pytest.mark.parametrize("argv, words", [
    (["mujoco", "--network", "original-best", "--timestep", "0"], ["--timestep 0.0", "> 0 s"]),
    (["mujoco", "--network", "original-best", "--timestep", "-0.001"], ["--timestep -0.001"]),
    (["mujoco", "--network", "original-best", "--timestep", "nan"], ["--timestep nan"]),
    (["mujoco", "--network", "original-best", "--timestep", "inf"], ["--timestep inf"]),
    (["mujoco", "--network", "original-best", "--timestep", "1.5e-5"], ["whole multiple of evaluation.dt"]),
    (["mujoco", "--network", "original-best", "--timestep", "20", "--duration", "1"], ["longer than the duration"]),
    (["mujoco", "--network", "original-best", "--duration", "0"], ["evaluation.duration = 0.0"]),
    (["mujoco", "--network", "original-best", "--duration", "-1"], ["evaluation.duration = -1.0"]),
    (["mujoco", "--network", "original-best", "--duration", "nan"], ["evaluation.duration = nan"]),
    (["mujoco", "--network", "original-best", "--duration", "inf"], ["evaluation.duration = inf"]),
    (["mujoco", "--network", "original-best", "--video", "walk.avi"], ["--video 'walk.avi'", ".mp4"]),
    (["mujoco", "--network", "original-best", "--video", "/nonexistent/walk.mp4"], ["folder does not exist"]),
    (["export", "mjcf", "--timestep", "0"], ["--timestep 0.0"]),
    (["export", "mjcf", "--timestep", "nan"], ["--timestep nan"]),
    (["export", "mjcf", "--timestep", "inf"], ["--timestep inf"]),
    (["simulate", "/nonexistent/run"], ["does not exist"]),
])
def test_bad_values_of_the_new_flags_are_one_line(argv, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("cpgwalk: error:"), err
    for w in words:
        assert w in err
    assert not any(tmp_path.iterdir())  # nothing written


def test_a_folder_without_best_json_is_refused(tmp_path, capsys):
    assert main(["analyze", str(tmp_path)]) == 2
    assert "without best.json" in capsys.readouterr().err


def test_the_genome_that_made_mujoco_diverge_runs_and_a_divergence_is_said_in_one_line(capsys):
    """tests/data/mujoco-unstable-*: a robust run's best genome on which MuJoCo's first step
    diverged while Link 1 was a point mass (inertia 1e-9 kg m^2) in the MJCF model."""
    import mujoco

    from cpgwalk import mujoco as cm
    cfg = load_config(DATA / "mujoco-unstable-config.toml", overrides={"evaluation.duration": 1.0})
    genes = load_genome(DATA / "mujoco-unstable-best.json", cfg)
    r = cm.run(genes, cfg)
    assert not r.fell and r.t_end == pytest.approx(1.0)
    # the hold keeps the hip in place, so the body really stood on its legs: not MuJoCo's reset pose
    assert np.all(r.knee_right_y > 0) and np.all(r.knee_left_y > 0)
    assert cm.link1_inertia(cfg) == pytest.approx(0.4 * 0.1 * 0.008 ** 2)  # a solid 8 mm sphere of 0.1 kg
    model = mujoco.MjModel.from_xml_string(cm.to_mjcf(cfg))
    assert model.body("link1").inertia[1] == pytest.approx(cm.link1_inertia(cfg))
    # with Link 1 a point mass again MuJoCo diverges in its first step: an error that says so, not a fall
    point = cfg.replace(body={"link1_inertia": 0.0})
    import cpgwalk.mujoco.mjcf as mjcf_module
    original = mjcf_module.link1_inertia
    try:
        mjcf_module.link1_inertia = lambda config: mjcf_module.TINY_INERTIA
        with pytest.raises(cm.MujocoDiverged) as info:
            cm.run(genes, point, duration=0.1)
    finally:
        mjcf_module.link1_inertia = original
    assert info.value.t == 0.0 and "QACC" in str(info.value) and "not a fall" in str(info.value)
    assert "\n" not in str(info.value)


def test_the_analysis_kernels_compile_in_a_child_process_for_the_parent(tmp_path):
    """With empty caches the analysis' scalar kernels are compiled by the child process while the
    parent compiles the population kernel: afterwards the parent loads them from Numba's cache.
    Checked by what the child leaves there: cache files for rollout.py's kernels."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "CPGWALK_KERNEL_DIR": str(tmp_path / "k")}
    res = subprocess.run([sys.executable, "-m", "cpgwalk.evaluation.precompile"], env=env, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    cached = {p.name.split(".")[1].rsplit("-", 1)[0] for p in (tmp_path / "numba").rglob("rollout.*.nbi")}
    assert {"run_one", "run_from", "start_state", "_advance"} <= cached, cached
    # a fresh process now runs simulate, start_state and continue_from without compiling any of them
    probe = ("import time; t = time.perf_counter(); from cpgwalk.evaluation.precompile import "
             "prepare_scalar_kernels as p; p(); from cpgwalk.core import rollout as r; "
             "print(all(len(f.stats.cache_hits) > 0 for f in (r.run_one, r.run_from, r.start_state)))")
    res = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=600)
    assert res.stdout.strip() == "True", res.stderr
