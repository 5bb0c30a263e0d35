"""genome.body: the body co-evolved with its CPG — a body per individual in every evaluator, against
physics invariants and the scalar path; the evolved body in best.json, config show, the MJCF export,
MuJoCo and the hardware check."""

from __future__ import annotations

import json

import numpy as np
import pytest
from free_body import free_body_invariants, free_config
from kernels import assert_lanes_equal_scalar

from cpgwalk import evaluate, evolve, load_config, simulate
from cpgwalk.cli import main
from cpgwalk.config import BODY_FIELDS
from cpgwalk.cpg.genome import P_BODY, decode, decoded_body, evolved_config
from cpgwalk.errors import ConfigError

BODY = {"genome.body": True}


def test_a_body_gene_at_its_range_ends_maps_to_the_range_ends_and_the_total_mass_can_be_held():
    cfg = load_config(overrides=BODY)
    assert cfg.n_genes == 25 + 6 and [g.name for g in cfg.genes[25:]] == [f"body_{n}" for n in BODY_FIELDS]
    genes = np.full((2, cfg.n_genes), 0.5)
    genes[0, 25:], genes[1, 25:] = 0.0, 1.0
    low, high = decoded_body(genes[0], cfg), decoded_body(genes[1], cfg)
    for name in BODY_FIELDS:
        lo, hi = getattr(cfg.genome, f"body_{name}_range")
        assert low[name] == lo and high[name] == hi, name
    held = load_config(overrides={**BODY, "genome.body_total_mass": True})
    b = held.body
    for row in np.random.default_rng(0).random((5, held.n_genes)):
        body = decoded_body(row, held)
        assert body["m"] + 2 * (body["m1"] + body["m2"]) == pytest.approx(b.m + 2 * (b.m1 + b.m2), rel=1e-12)
        assert body["l1"] == decoded_body(row, cfg)["l1"]  # lengths as decoded
    assert decoded_body(genes[0, :25], load_config()) is None


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_free_evolved_body_keeps_its_centre_of_mass_and_zero_angular_momentum(seed):
    """No gravity, no ground: the kernel must move the genome's body, with its masses and lengths."""
    cfg = free_config(**BODY)
    genes = np.random.default_rng(seed).random(cfg.n_genes)
    genes[21:25] = 1.0  # feedback on (no ground: no effect) and the weights on: the legs move
    r = simulate(genes, cfg, record_every=1)
    own = evolved_config(genes, cfg)
    com, L, scale = free_body_invariants(r, own)
    assert np.abs(com - com[0]).max() < 1e-12
    # the recorded links have the genome's lengths
    knee = np.stack([r.data["knee_right_x"] - r.hip_x, r.data["knee_right_y"] - r.hip_y], axis=1)
    assert np.allclose(np.linalg.norm(knee, axis=1), own.body.l1, atol=1e-12)
    inner = slice(2, -2)
    assert scale[inner].max() > 1e-5
    # central differences of fast legs: 1e-5 of the scale (the [body] section's masses instead of the
    # genome's leave about 1e-1)
    assert np.abs(L[inner]).max() < 1e-5 * scale[inner].max()


@pytest.mark.parametrize("preset, extra", [("paper", {}), ("paper", {"terrain.fourier_a": [0.003],
                                                                      "terrain.fourier_b": [0.001]}),
                                           ("original", {}), ("paper", {"genome.layout": "balance"})])
def test_lanes_equal_scalar_with_a_different_body_in_every_lane(preset, extra):
    cfg = load_config(preset=preset, overrides={**BODY, "evaluation.duration": 1.5, **extra})
    genes = np.random.default_rng(7).random((40, cfg.n_genes))
    if cfg.genome.layout == "balance":
        genes[:, 28] = 1.0  # foot placement on: its gain is per mass, each lane's own (eq. 5.8)
    assert_lanes_equal_scalar(genes, cfg)
    shared = genes.copy()
    shared[:, -6:] = genes[0, -6:]  # one body for all: the results change with the body
    assert not np.array_equal(evaluate(genes, cfg).fitness, evaluate(shared, cfg).fitness)


def test_an_evolved_body_evaluates_as_that_body_configured():
    cfg = load_config(overrides={**BODY, "evaluation.duration": 2.0})
    genes = np.random.default_rng(4).random((6, cfg.n_genes))
    for row in genes:
        own = evolved_config(row, cfg)
        plain = own.replace(genome={"body": False})  # the same body as [body], the CPG genes alone
        assert simulate(row, cfg).fitness == simulate(row, own).fitness
        assert simulate(row, cfg).fitness == pytest.approx(simulate(row[:25], plain).fitness, abs=1e-12)


@pytest.mark.parametrize("overrides, name", [
    ({"genome.body_l1_range": [0.0, 0.1]}, "genome.body_l1_range"),
    ({"genome.body_m_range": [0.2, 0.1]}, "genome.body_m_range"),
    ({"genome.body_link1_inertia_range": [-1.0, 1.0]}, "genome.body_link1_inertia_range"),
    ({"genome.body": True, "start.hip_height": 0.15}, "start.hip_height"),
    ({"genome.body": True, "genome.body_l1_range": [0.01, 0.02], "genome.body_l2_range": [0.01, 0.02]},
     "shortest leg"),
    ({"genome.body": "yes"}, "genome.body"),
])
def test_bad_body_values_are_one_line_errors(overrides, name):
    with pytest.raises(ConfigError) as err:
        load_config(overrides=overrides)
    assert name in str(err.value) and "\n" not in str(err.value)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("body") / "run"
    assert main(["evolve", "--set", "genome.body=true", "--population", "16", "--generations", "2",
                 "--duration", "1", "--out", str(out), "--quiet", "--no-analysis"]) == 0
    return out


def test_the_evolved_body_is_in_best_json_config_show_and_the_mjcf_export(run, tmp_path, capsys):
    import mujoco
    doc = json.loads((run / "best.json").read_text())
    cfg = load_config(overrides=BODY)
    assert doc["body"] == decoded_body(np.array(doc["genes"]), cfg)
    assert main(["config", "show", str(run)]) == 0
    shown = capsys.readouterr().out
    assert f"l1 = {doc['body']['l1']!r}" in shown and f"m2 = {doc['body']['m2']!r}" in shown
    xml = tmp_path / "walker.xml"
    assert main(["export", "mjcf", str(run), "--out", str(xml)]) == 0
    model = mujoco.MjModel.from_xml_path(str(xml))
    b = doc["body"]
    assert model.body_subtreemass[1] == pytest.approx(b["m"] + 2 * (b["m1"] + b["m2"]), rel=1e-9)
    from cpgwalk import mujoco as cm
    r = cm.run(np.array(doc["genes"]), load_config(overrides={**BODY, "evaluation.duration": 0.3}))
    assert np.all(np.isfinite(r.hip_x))


def test_the_hardware_refuses_a_genome_of_another_body_unless_told(run, tmp_path, capsys):
    out = tmp_path / "frames.csv"
    assert main(["hardware", str(run), "--dry-run", str(out), "--duration", "0.2", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "evolved body" in err and not out.exists()
    assert main(["hardware", str(run), "--dry-run", str(out), "--duration", "0.2", "--quiet", "--any-body"]) == 0
    assert out.exists()


def test_body_genes_work_with_every_optimizer(tmp_path):
    for optimizer in ("cmaes", "map-elites"):
        cfg = load_config(overrides={**BODY, "ga.population": 12, "ga.generations": 2, "evaluation.duration": 0.5,
                                     "ga.optimizer": optimizer, "qd.emitters": 4})
        result = evolve(cfg, seed=0, out_dir=tmp_path / optimizer)
        assert decode(result.best_genes, cfg)[0, P_BODY:P_BODY + 6].min() > 0  # the evolved body's six


def test_the_bodies_figure_draws_each_body_to_scale():
    from cpgwalk.viz.bodies import bodies_figure
    cfg = load_config(overrides=BODY)
    paper = {name: float(getattr(cfg.body, name)) for name in BODY_FIELDS}
    longer = {**paper, "l1": 0.12, "l2": 0.13}
    fig = bodies_figure([("long", longer)], paper)
    ax = fig.axes[0]
    tops = sorted(max(line.get_ydata()) for line in ax.get_lines() if len(line.get_ydata()) == 2
                  and line.get_xdata()[0] == line.get_xdata()[1])
    assert tops[-1] == pytest.approx(0.25) and tops[0] == pytest.approx(0.10)  # hip of the long body, paper's knee


def test_the_restart_api_carries_an_evolved_body_on():
    from cpgwalk.evaluation.simulate import continue_from, start_state
    cfg = load_config(overrides={**BODY, "evaluation.duration": 1.5})
    for row in np.random.default_rng(6).random((4, cfg.n_genes)):
        whole = simulate(row, cfg)
        _, state, stopped = continue_from(row, cfg, start_state(row, cfg), until="right")
        rest, end, _ = continue_from(row, cfg, state) if stopped and not whole.fell else (whole, None, False)
        assert rest.fitness == whole.fitness and rest.fell == whole.fell
