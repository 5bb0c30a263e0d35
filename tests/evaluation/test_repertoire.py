"""A repertoire's switching controller (docs/model.md eq. 5.13, `cpg.repertoire`): from placing, the elite
whose slope is nearest the sensed gradient drives the CPG, its state carried across a switch.

Checked against computations that do not use the switching code: elites that are all one genome give
that genome's own run bit for bit; a switch equals the first elite's run stopped at the switch's step
(the CPG-RL kernel, unmodulated) and continued by the second elite's (`continue_from` without a
repertoire); the gradient the run ends with equals eq. 5.10 worked in NumPy over the recorded feet, and
on a plane the plane's. The file's paths resolve against the config file that names them; bad files
are refused in one line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from kernels import feet_line, state_after_steps

from cpgwalk import load_config, simulate
from cpgwalk.config import Repertoire, read_repertoire, write_repertoire
from cpgwalk.core.layout import S_GRADIENT
from cpgwalk.cpg.genome import decode, load_genome
from cpgwalk.errors import ConfigError
from cpgwalk.evaluation.simulate import continue_from, evaluate_params, start_state

DATA = Path(__file__).parent.parent / "data" / "robust-study-seed0-best.json"  # tests/data/README.md
BASE = {"genome.layout": "tilt", "start.hip_split": 0.4, "evaluation.dt": 1e-4, "evaluation.duration": 3.0,
        "cpg.slope_min_span": 0.02}


def _walker(cfg) -> np.ndarray:
    return load_genome(DATA, cfg)


def _other(genes: np.ndarray) -> np.ndarray:
    """A second elite near the walker: its tonic input u0 and its time constant tau moved."""
    other = genes.copy()
    other[1] = min(1.0, other[1] + 0.04)
    other[2] = max(0.0, other[2] - 0.03)
    return other


def _with(tmp_path: Path, cfg, slopes, genes, name: str = "rep.json"):
    write_repertoire(tmp_path / name, Repertoire(np.array(slopes, dtype=float), np.stack(genes), np.zeros(len(genes))))
    return cfg.replace(cpg={"repertoire": str(tmp_path / name)})


@pytest.mark.parametrize("slope", [-2.0, 3.0])
def test_elites_of_one_genome_give_its_own_run_bit_for_bit(tmp_path, slope):
    cfg = load_config(overrides={**BASE, "terrain.slope": slope})
    g = _walker(cfg)
    alone = simulate(g, cfg, record_every=50)
    switching = simulate(g, _with(tmp_path, cfg, [-4.0, -2.0, 0.0, 2.0, 4.0], [g] * 5), record_every=50)
    assert not alone.fell and alone.fitness > 0.5
    assert (switching.fitness, switching.fell, switching.t_end) == (alone.fitness, alone.fell, alone.t_end)
    for name in ("hip_x", "theta1", "y_RH_F", "knee_left"):
        np.testing.assert_array_equal(switching.data[name], alone.data[name])


def test_a_switch_is_the_first_elites_run_continued_by_the_second(tmp_path):
    cfg = load_config(overrides={**BASE, "terrain.slope": 3.0})
    g0 = _walker(cfg)
    g1 = _other(g0)
    rep = _with(tmp_path, cfg, [0.0, 3.0], [g0, g1])
    controller = simulate(g0, rep, record_every=1)
    alone = simulate(g0, cfg, record_every=1)
    differ = np.flatnonzero(controller.data["y_RH_F"] != alone.data["y_RH_F"])
    assert differ.size, "no switch happened"
    k = int(differ[0]) - 1  # the switch is loaded at the top of body step k: row k + 1 is the first to differ
    assert k > 0
    # the reference: g0's own run for k steps (the CPG-RL kernel, unmodulated), then g1's from that state
    reference, _, _ = continue_from(g1, cfg, state_after_steps(g0, cfg, k), record_every=1)
    assert (controller.fitness, controller.fell, controller.t_end) == (reference.fitness, reference.fell,
                                                                       reference.t_end)
    np.testing.assert_array_equal(controller.data["hip_x"][k:], reference.data["hip_x"])


def test_the_gradient_is_eq_5_10_over_the_recorded_feet_and_the_planes(tmp_path):
    cfg = load_config(overrides={**BASE, "terrain.slope": 3.0})
    g0 = _walker(cfg)
    rep = _with(tmp_path, cfg, [0.0, 3.0], [g0, _other(g0)])
    r = simulate(g0, rep, record_every=1)
    _, end, _ = continue_from(g0, rep, start_state(g0, rep))
    # eq. 5.10 by hand: at each step where a foot's contact begins with the other down and the feet
    # >= min_span apart (relative to the hip, as the body measures them), g <- g + f (m - g); the first whole
    d = r.data
    g = math.nan
    c = rep.cpg
    for i in range(len(d["t"]) - 1):  # row i, the state after i steps, is what the top of step i senses
        on_r, on_l = d["contact_right"][i] > 0.5, d["contact_left"][i] > 0.5
        was_r, was_l = (d["contact_right"][i - 1] > 0.5, d["contact_left"][i - 1] > 0.5) if i else (False, False)
        down = (on_r and not was_r) or (on_l and not was_l)
        dx = d["foot_right_x"][i] - d["foot_left_x"][i]
        if down and on_r and on_l and abs(dx) >= c.slope_min_span:
            m = (d["foot_right_y"][i] - d["foot_left_y"][i]) / dx
            g = m if math.isnan(g) else g + c.slope_filter * (m - g)
            g = min(max(g, -c.slope_limit), c.slope_limit)
    assert end.values[S_GRADIENT] == pytest.approx(g, abs=1e-9)
    assert end.values[S_GRADIENT] == pytest.approx(math.tan(math.radians(3.0)), abs=0.0125)


def test_evaluate_runs_the_controller_as_simulate_does(tmp_path):
    cfg = load_config(overrides={**BASE, "terrain.slope": -2.0})
    g0 = _walker(cfg)
    rep = _with(tmp_path, cfg, [-2.0, 0.0], [_other(g0), g0])
    batch = evaluate_params(decode(np.stack([g0, _other(g0)]), rep), rep, threads=2)
    for i, genes in enumerate((g0, _other(g0))):
        one = simulate(genes, rep)
        assert (batch.fitness[i], batch.fell[i], batch.t_end[i]) == (one.fitness, one.fell, one.t_end)


def test_a_relative_path_resolves_against_the_config_file(tmp_path, monkeypatch):
    cfg = load_config(overrides=BASE)
    g = _walker(cfg)
    (tmp_path / "run").mkdir()
    write_repertoire(tmp_path / "run" / "repertoire.json", Repertoire(np.array([0.0]), g[None, :], np.zeros(1)))
    (tmp_path / "run" / "config.toml").write_text('[genome]\nlayout = "tilt"\n[cpg]\nrepertoire = "repertoire.json"\n')
    monkeypatch.chdir(tmp_path)
    loaded = load_config(path=Path("run") / "config.toml")
    assert Path(loaded.cpg.repertoire) == (tmp_path / "run" / "repertoire.json").resolve()
    assert read_repertoire(loaded).slopes_deg.tolist() == [0.0]


@pytest.mark.parametrize("content, words", [
    ("not json", "not JSON"),
    (json.dumps({"format": "other"}), "not a repertoire file"),
    (json.dumps({"format": "cpgwalk-repertoire/1", "slopes_deg": [0.0], "genes": [[0.5] * 3], "fitness": [1.0]}),
     "expected (1, 27)"),
    (json.dumps({"format": "cpgwalk-repertoire/1", "slopes_deg": [2.0, 1.0], "genes": [[0.5] * 27] * 2,
                 "fitness": [1.0, 1.0]}), "strictly ascending"),
    (json.dumps({"format": "cpgwalk-repertoire/1", "slopes_deg": [0.0], "genes": [[1.5] * 27], "fitness": [1.0]}),
     "in [0, 1]"),
])
def test_a_bad_repertoire_is_refused_in_one_line(tmp_path, content, words):
    (tmp_path / "r.json").write_text(content)
    with pytest.raises(ConfigError, match="cpg.repertoire") as err:
        load_config(overrides={**BASE, "cpg.repertoire": str(tmp_path / "r.json")})
    assert words in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="no such file"):
        load_config(overrides={**BASE, "cpg.repertoire": str(tmp_path / "missing.json")})
    with pytest.raises(ConfigError, match="slope layout|schedules its own"):
        load_config(overrides={"genome.layout": "slope", "cpg.repertoire": str(tmp_path / "r.json")})


def test_the_host_cpg_switches_on_the_slope_its_feet_sense(tmp_path):
    """`WarmCpg` (MuJoCo's loop, the Gymnasium policy): unmeasured, the 0 deg elite; the first touchdown's
    line through the feet that eq. 1.3 places from the sensed angles is taken whole and the nearest elite
    drives the CPG from then on, its neurons' state carried."""
    from cpgwalk.evaluation.hostcpg import WarmCpg
    cfg = load_config(overrides=BASE)
    g0 = _walker(cfg)
    g1 = _other(g0)
    rep = _with(tmp_path, cfg, [0.0, 5.0], [g0, g1])
    theta1, hips, knees = 0.07, (np.pi + 0.3, np.pi - 0.3), (0.0, 0.0)  # straight legs tilted: a 4 deg line
    m = feet_line(cfg.body, theta1, hips, knees)
    assert m > math.tan(math.radians(2.5))  # nearer the 5 deg elite than the flat one
    sensed = np.array([theta1, hips[0], hips[1], knees[0], knees[1]])
    cpg = WarmCpg(decode(g0, cfg)[0], rep)
    assert cpg.active == 0 and math.isnan(cpg.gradient)
    assert cpg.advance_sensed(sensed, 0.0, 1.0, np.zeros(0), np.zeros(4), 0.0, 20)  # left in stance: no line
    assert cpg.active == 0 and math.isnan(cpg.gradient)
    u_before = cpg.u.copy()
    assert cpg.advance_sensed(sensed, 1.0, 1.0, np.zeros(0), np.zeros(4), 0.0, 1)  # the right comes down
    assert cpg.gradient == pytest.approx(m, rel=1e-12)
    assert cpg.active == 1 and np.array_equal(cpg.p, decode(g1, cfg)[0])
    other = WarmCpg(decode(g1, cfg)[0], cfg)
    np.testing.assert_array_equal(cpg.dt_tau, other.dt_tau)
    assert np.max(np.abs(cpg.u - u_before)) < 0.5  # one step on from where it was, not a fresh warm-up


def test_mujoco_runs_the_controller_and_the_hardware_host_names_it(tmp_path):
    from cpgwalk import mujoco as cm
    from cpgwalk.hardware.host import HostCpg
    cfg = load_config(overrides={**BASE, "evaluation.duration": 2.0, "terrain.slope": 3.0})
    g0 = _walker(cfg)
    rep = _with(tmp_path, cfg, [0.0, 3.0], [g0, _other(g0)])
    a = cm.run(g0, rep, record_every=10)
    b = cm.run(g0, cfg, record_every=10)
    assert np.all(np.isfinite(a.hip_x)) and not np.array_equal(a.hip_x, b.hip_x)  # it sensed the slope and switched
    host = HostCpg(decode(g0, cfg)[0], rep)
    assert any(x.startswith("the repertoire of 2 elites") and "+0 deg elite" in x for x in host.unsensed)


def test_the_cpg_rl_environment_refuses_a_repertoire(tmp_path):
    from cpgwalk.envs.cpg_rl import FiveLinkCpgEnv
    cfg = load_config(overrides=BASE)
    rep = _with(tmp_path, cfg, [0.0], [_walker(cfg)])
    with pytest.raises(ConfigError, match="cpg.repertoire"):
        FiveLinkCpgEnv(network=str(DATA), config=rep)


def test_the_gpu_backend_refuses_a_repertoire(tmp_path):
    from cpgwalk.evaluation.cuda import CudaEvaluator
    cfg = load_config(overrides=BASE)
    with pytest.raises(ConfigError, match="cpg.repertoire .* --backend cuda"):
        CudaEvaluator(_with(tmp_path, cfg, [0.0], [_walker(cfg)]))


def test_the_file_is_parsed_once_per_version_of_it(tmp_path):
    """read_repertoire parses a file once (simulate, continue_from and every evaluation read it), and again
    when it changes."""
    import os

    from cpgwalk.config import repertoire as rep
    cfg = load_config(preset="paper")
    genes = np.full(cfg.n_genes, 0.5)
    with_file = _with(tmp_path, cfg, [0.0], [genes])
    before = rep._parsed.cache_info()
    first, second = read_repertoire(with_file), read_repertoire(with_file)
    after = rep._parsed.cache_info()
    assert (after.misses - before.misses, after.hits - before.hits) == (1, 1)
    assert np.array_equal(first.genes, second.genes)
    path = tmp_path / "rep.json"
    stamp = path.stat().st_mtime_ns
    _with(tmp_path, cfg, [2.0], [genes])
    os.utime(path, ns=(stamp + 10**6, stamp + 10**6))  # a new version, whatever the clock's resolution
    assert read_repertoire(with_file).slopes_deg[0] == 2.0
