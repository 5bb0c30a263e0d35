"""The feedback paths as records (spec.genes.FEEDBACK_PATHS): every layout is its paths' genes, and
what reads the records (the kernels' model flags, the hardware host's list of what it cannot sense)
does what the layouts' documented paths say."""

import numpy as np
import pytest

from cpgwalk import load_config
from cpgwalk.core import layout as L
from cpgwalk.cpg.genome import decode
from cpgwalk.evaluation.pack import model_arrays
from cpgwalk.hardware.host import HostCpg
from cpgwalk.spec.genes import FEEDBACK_PATHS, GENE_LAYOUTS, LAYOUT_PATHS
from cpgwalk.spec.params import PARAM_NAMES

# docs/model.md §5-6 by hand: each layout's gene count, and which of the flagged paths (eqs. 5.8-5.12) it runs
GENES = {"paper": 25, "original": 22, "tilt": 27, "balance": 31, "slope": 41, "gyro": 33, "reflex": 45}
FLAGGED = {"paper": (), "original": (), "tilt": (), "balance": ("placement", "reset"),
           "slope": ("placement", "reset", "slope"), "gyro": ("placement", "reset", "gyro"),
           "reflex": ("placement", "reset", "reflex")}


def test_every_layout_is_its_base_genes_then_its_paths_genes():
    assert {layout: len(genes) for layout, genes in GENE_LAYOUTS.items()} == GENES
    paper_base = GENE_LAYOUTS["paper"][:GENES["paper"] - 4]  # all but a1, a2 and their switches
    for layout in ("paper", "tilt", "balance", "slope", "gyro", "reflex"):
        own = tuple(g for name in LAYOUT_PATHS[layout] for g in FEEDBACK_PATHS[name].genes)
        assert GENE_LAYOUTS[layout] == paper_base + own, layout
    # a path's parameters are the genes' parameters it sets (switches set the same parameter)
    for path in FEEDBACK_PATHS.values():
        assert {g.parameter for g in path.genes} == set(path.parameters), path.name


@pytest.mark.parametrize("layout", list(GENES))
def test_the_model_flags_are_those_of_the_layouts_paths(layout):
    model = model_arrays(load_config(overrides={"genome.layout": layout})).model
    flags = {"placement": L.M_PLACEMENT, "reset": L.M_RESET, "slope": L.M_SENSED, "gyro": L.M_GYRO,
             "reflex": L.M_REFLEX}
    assert {name for name, i in flags.items() if model[i] == 1.0} == set(FLAGGED[layout])
    assert all(model[i] in (0.0, 1.0) for i in flags.values())


def test_the_host_names_each_path_it_cannot_sense_with_its_set_gains():
    cfg = load_config(overrides={"genome.layout": "slope"})
    params = decode(np.full((1, cfg.n_genes), 0.75), cfg)[0]  # every gain set, every switch on
    notes = HostCpg(params, cfg).unsensed
    # tilt, placement and the sensed slope need sensors a host streaming commands lacks; joint angles and
    # touchdowns it takes from the commanded pose
    assert [n.split(" = ")[0] for n in notes] == ["a3", "a4", "a5"]
    assert "no velocity is sensed" in notes[1] and "and 8 more of its gains" in notes[2]
    assert HostCpg(params, cfg, feedback=False).unsensed == []


def test_the_host_names_the_servo_reflexes_it_cannot_sense_and_only_where_one_is_on():
    cfg = load_config(overrides={"genome.layout": "reflex"})
    names = [g.name for g in cfg.genes]
    genes = np.full((1, cfg.n_genes), 0.75)
    notes = HostCpg(decode(genes, cfg)[0], cfg).unsensed
    assert any("the servo reflexes" in n for n in notes)
    for switch in ("swing_gain_on", "step_hip_on", "step_knee_on", "torso_gain_on"):
        genes[0, names.index(switch)] = 0.0  # every reflex off: its targets are 0 too, nothing to name
    params = decode(genes, cfg)[0]
    assert not any(params[PARAM_NAMES.index(q)] for q in FEEDBACK_PATHS["reflex"].parameters)
    assert not any("the servo reflexes" in n for n in HostCpg(params, cfg).unsensed)
