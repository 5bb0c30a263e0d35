"""Gait descriptors from the compiled evaluator, and quality diversity through pyribs (the real library).

The descriptors are checked against `analysis.gait.measure` of the recorded trajectory (an independent
computation from the recorded channels), against hand-made contact sequences, and the archive against
pyribs' own GridArchive fed the same genomes directly."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cpgwalk import evaluate, load_config, networks, simulate
from cpgwalk.analysis.gait import measure
from cpgwalk.cli import main
from cpgwalk.core.step import DESCRIPTORS, MIN_SWING, BodyState, counted, counters_start
from cpgwalk.errors import ConfigError

# how closely the kernels' step-by-step descriptors and the recorded trajectory's (every 10 steps) agree
TOLERANCE = {"hip_height": 1e-3, "tilt_max": 2e-3, "slip_per_m": 2e-3, "touchdowns": 0.0, "duty_factor": 2e-3,
             "speed": 5e-3}


def _subjects():
    paper = load_config(overrides={"evaluation.duration": 4.0})
    genes = np.random.default_rng(4).random((4, paper.n_genes))
    yield networks.original_best(), load_config(preset="original", overrides={"evaluation.duration": 4.0})
    for g in genes:
        yield g, paper


def test_descriptors_equal_the_analysis_of_the_recorded_trajectory():
    compared = 0
    for subject, cfg in _subjects():
        r = simulate(subject, cfg, record_every=10)
        ours = r.descriptors
        theirs = measure(r.data, cfg, r.fell, r.t_end).descriptors
        assert set(ours) == set(DESCRIPTORS) == set(theirs)
        for name in DESCRIPTORS:
            if math.isnan(theirs[name]):
                continue
            assert abs(ours[name] - theirs[name]) <= TOLERANCE[name] * max(1.0, abs(theirs[name])), (name, ours,
                                                                                                     theirs)
            compared += 1
    assert compared >= 25
    stored = simulate(networks.original_best(), load_config(preset="original"))
    assert stored.descriptors["touchdowns"] == 13  # the stored network's 13 alternating steps in 10 s (analyze)


def test_a_planted_stance_has_no_slip_and_infinite_friction_never_slides():
    cfg = load_config(preset="original")  # mu = inf: the anchors cannot slide
    r = simulate(networks.original_best(), cfg)
    assert r.descriptors["slip_per_m"] == 0.0
    slippery = load_config(overrides={"ground.mu": 0.3, "evaluation.duration": 3.0})
    assert simulate(networks.original_best(), slippery).descriptors["slip_per_m"] > 0.0


def _state(contact_r: bool, contact_l: bool, theta1: float = 0.0, hip_y: float = 0.2) -> BodyState:
    zero = [0.0] * 29
    st = BodyState(*zero)
    return st._replace(contact_r=contact_r, contact_l=contact_l, theta1=theta1, hip_y=hip_y)


def test_touchdowns_and_stance_of_a_hand_made_contact_sequence():
    """dt = 0.01 s, so a swing is >= MIN_SWING / dt = 15 steps in the air. Right: lands at step 0
    (the landing, no step), airborne 10-39, down at 40 (step 1); a 3-step bounce at 50-52. Left:
    lands at 5, airborne 20-54, down at 55 (step 2), airborne 70-99, down at 100 — but the right did not
    step in between, so it does not alternate and is not counted. Stance: every contact step plus the
    bounce's 3 air steps."""
    min_swing = round(MIN_SWING / 0.01)
    right = [s < 10 or 40 <= s < 50 or s >= 53 for s in range(110)]
    left = [5 <= s < 20 or 55 <= s < 70 or s >= 100 for s in range(110)]
    c = counters_start()
    for s in range(110):
        c = counted(c, _state(right[s], left[s], theta1=0.01 * (s % 7) - 0.03), 0.0, s < 3, float(min_swing))
    assert c.touchdowns == 2.0
    assert c.stance == sum(right) + sum(left) + 3
    assert c.tilt_max == pytest.approx(0.03)
    assert c.hip_height_sum == pytest.approx(0.2 * 107)  # the 3 held steps are not counted


def test_the_hip_height_and_speed_of_a_still_body():
    cfg = load_config(overrides={"evaluation.duration": 0.15, "start.hold": 0.2})  # held all along
    r = simulate(networks.original_best(), cfg)
    assert math.isnan(r.descriptors["hip_height"])  # no step after the hold
    assert r.descriptors["speed"] == 0.0 and r.descriptors["touchdowns"] == 0.0


QD = {"ga.population": 40, "ga.generations": 4, "evaluation.duration": 1.5, "qd.emitters": 4,
      "qd.descriptors": ["duty_factor", "speed"], "qd.ranges": [[0.0, 1.0], [-0.3, 0.5]], "qd.bins": [8, 8]}


@pytest.mark.parametrize("optimizer", ["map-elites", "cma-me"])
def test_the_archive_equals_pyribs_fed_the_same_genomes(optimizer):
    from ribs.archives import GridArchive

    from cpgwalk.evolution.qd import QualityDiversity
    cfg = load_config(overrides={**QD, "ga.optimizer": optimizer})
    qd = QualityDiversity(cfg, seed=5)
    direct = GridArchive(solution_dim=cfg.n_genes, dims=[8, 8], ranges=[(0.0, 1.0), (-0.3, 0.5)])
    columns = [DESCRIPTORS.index(n) for n in cfg.qd.descriptors]
    for _ in range(3):
        genes = qd.ask()
        res = evaluate(genes, cfg)
        qd.tell(res)
        ok = np.isfinite(res.fitness)
        direct.add(genes[ok], res.fitness[ok], res.descriptors[ok][:, columns])
    e = qd.elites()
    data = direct.data()
    order = np.argsort(data["index"])
    assert len(e.fitness) == len(direct) > 1
    assert np.array_equal(e.cells, data["index"][order])
    assert np.array_equal(e.fitness, data["objective"][order])
    assert np.array_equal(e.genes, data["solution"][order])
    assert qd.best_fitness == e.fitness.max()


def test_a_small_quality_diversity_run_fills_cells_and_the_archive_command_lists_filters_exports(tmp_path,
                                                                                                   capsys):
    out = tmp_path / "qd"
    args = ["evolve", "--optimizer", "map-elites", "--out", str(out), "--quiet", "--no-analysis", "--seed", "1"]
    for key, value in QD.items():
        args += ["--set", f"{key}={json.dumps(value)}"]
    assert main(args) == 0
    with np.load(out / "archive.npz") as z:
        assert len(z["fitness"]) > 1 and len(set(z["cells"].tolist())) == len(z["fitness"])
        n = len(z["fitness"])
        best = float(z["fitness"].max())
    history = (out / "history.csv").read_text().splitlines()
    assert history[0].endswith("coverage,qd_score,elites") and len(history) == 5
    assert json.loads((out / "best.json").read_text())["fitness"] == best  # best.json is the best elite
    capsys.readouterr()
    assert main(["archive", str(out), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == n and rows[0]["fitness"] == best
    assert main(["archive", str(out), "--where", "fell=no distance>0", "--json"]) == 0
    kept = json.loads(capsys.readouterr().out)
    assert all(not r["fell"] and r["distance"] > 0 for r in kept)
    assert main(["archive", str(out), "--top", "2", "--export", str(tmp_path / "elites")]) == 0
    files = sorted((tmp_path / "elites").glob("elite-*.json"))
    assert len(files) == 2 and (tmp_path / "elites" / "config.toml").exists()
    capsys.readouterr()
    assert main(["simulate", str(files[0])]) == 0  # under the run's configuration, beside the files
    assert f"fitness      {json.loads(files[0].read_text())['fitness']:.4f} m" in capsys.readouterr().out


@pytest.mark.parametrize("override, words", [
    ({"qd.descriptors": ["speed", "nonsense"]}, "qd.descriptors"),
    ({"qd.descriptors": ["speed", "speed"]}, "qd.descriptors"),
    ({"qd.descriptors": []}, "qd.descriptors"),
    ({"qd.ranges": [[0.0, 1.0]]}, "qd.ranges"),
    ({"qd.ranges": [[1.0, 0.0], [0.0, 1.0]]}, "qd.ranges"),
    ({"qd.bins": [10, 0]}, "qd.bins"),
    ({"qd.bins": [2000, 2000]}, "qd.bins"),
    ({"qd.emitters": 0}, "qd.emitters"),
    ({"qd.emitters": 7, "ga.optimizer": "map-elites"}, "qd.emitters"),
    ({"qd.sigma": -0.1}, "qd.sigma"),
    ({"qd.score_offset": math.nan}, "qd.score_offset"),
    ({"ga.optimizer": "novelty"}, "ga.optimizer"),
])
def test_every_bad_qd_value_is_one_line(override, words):
    with pytest.raises(ConfigError) as info:
        load_config(overrides=override)
    message = str(info.value)
    assert "\n" not in message and words in message


def test_bad_archive_requests_are_one_line(tmp_path, capsys):
    assert main(["archive", str(tmp_path)]) == 2
    assert "no archive.npz" in capsys.readouterr().err


def test_the_heatmap_shows_each_elites_fitness_in_its_cell_and_plot_and_report_draw_it(tmp_path, capsys):
    from cpgwalk.analysis.archive import cell_grid
    out = tmp_path / "qd"
    args = ["evolve", "--optimizer", "cma-me", "--out", str(out), "--quiet", "--no-analysis", "--seed", "2"]
    for key, value in {**QD, "ga.generations": 2}.items():
        args += ["--set", f"{key}={json.dumps(value)}"]
    assert main(args) == 0
    from cpgwalk.evolution.qd import load_archive
    archive = load_archive(out / "archive.npz")
    grid = cell_grid(archive, archive["fitness"])
    # the grid by hand: cell index c is (c // 8, c % 8) on the 8 x 8 grid (row-major, as pyribs numbers them)
    for c, f in zip(archive["cells"], archive["fitness"], strict=True):
        assert grid[c // 8, c % 8] == f
    assert np.isnan(grid).sum() == 64 - len(archive["fitness"])
    capsys.readouterr()
    assert main(["plot", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "evolution-archive.png" in printed and "evolution-coverage.png" in printed
    assert (out / "evolution-archive.png").stat().st_size > 10_000
    assert main(["report", str(out)]) == 0
    page = (out / "report" / "report.html").read_text()
    assert "<h2>Archive</h2>" in page and "<h2>Coverage and QD score</h2>" in page


def test_without_pyribs_the_run_is_refused_in_one_line_before_its_directory_exists(tmp_path, monkeypatch, capsys):
    import builtins
    real_import = builtins.__import__

    def no_ribs(name, *args, **kwargs):
        if name == "ribs" or name.startswith("ribs."):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)
    monkeypatch.setattr(builtins, "__import__", no_ribs)
    out = tmp_path / "run"
    assert main(["evolve", "--optimizer", "map-elites", "--out", str(out), "--quiet", "--no-analysis"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "pyribs" in err and not out.exists()
