import json

import numpy as np
import pytest

from cpgwalk import GenomeError, load_config, networks
from cpgwalk.cpg.genome import PARAM_NAMES, decode, encode_network, gene_names, load_genome, weight_matrix


def test_gene_counts_and_linear_ranges():
    paper, orig = load_config(), load_config(preset="original")
    assert len(gene_names("paper")) == 25 and len(gene_names("original")) == 22
    zeros, ones = decode(np.zeros(25), paper)[0], decode(np.ones(25), paper)[0]
    p = dict(zip(PARAM_NAMES, ones, strict=True))
    assert p["w"] == 0.0 and p["u0"] == 5.0 and p["tau"] == 0.5 and p["beta"] == 5.0 and p["w1"] == 2.0
    assert p["a1"] == 2.0
    z = dict(zip(PARAM_NAMES, zeros, strict=True))
    assert z["w"] == -4.0 and z["tau"] == 0.005 and z["w1"] == 0.0  # switches off -> 0
    half = np.full(25, 0.5)
    h = dict(zip(PARAM_NAMES, decode(half, paper)[0], strict=True))
    assert h["w1"] == 0.0 and h["u0"] == 2.5 and h["a2"] == 1.0  # switch at 0.5 is on
    o = dict(zip(PARAM_NAMES, decode(np.zeros(22), orig)[0], strict=True))
    assert o["w"] == -2.0  # fixed in the original layout


def test_switch_threshold_turns_weights_off():
    cfg = load_config()
    g = np.full(25, 0.9)
    g[13] = 0.49  # switch of w1
    p = dict(zip(PARAM_NAMES, decode(g, cfg)[0], strict=True))
    assert p["w1"] == 0.0 and p["w2"] != 0.0


@pytest.mark.parametrize("preset", ["paper", "original"])
def test_encode_decode_named_network(preset):
    cfg = load_config(preset=preset)
    net = networks.original_best()
    genes = encode_network(net, cfg)
    np.testing.assert_allclose(decode(genes, cfg)[0], net.to_params(), atol=1e-12)


def test_weight_matrix_matches_model_md_template():
    net = networks.original_best()
    W = weight_matrix(net, load_config())
    # RH-F <- LH-F = w1 and its mirror LH-F <- RH-F; RK-F <- RH-F = w5; RK-E <- RH-F = w7
    assert W[0, 2] == W[2, 0] == -0.607
    assert W[4, 0] == W[6, 2] == -1.694
    assert W[5, 0] == W[7, 2] == -1.934
    assert W[0, 1] == W[1, 0] == -2.0
    assert not W[:4, 4:].any()  # knees never drive hips
    assert np.count_nonzero(W) == 8 + 2 * 4  # six connections out of sixteen, mirrored


def test_bad_genomes(tmp_path):
    cfg = load_config()
    with pytest.raises(GenomeError, match="25 genes"):
        decode(np.zeros(24), cfg)
    with pytest.raises(GenomeError, match=r"\[0, 1\]"):
        decode(np.full(25, 1.5), cfg)
    with pytest.raises(GenomeError, match="non-finite"):
        decode(np.full(25, np.nan), cfg)
    f = tmp_path / "g.json"
    f.write_text("{not json")
    with pytest.raises(GenomeError, match="not valid JSON"):
        load_genome(f, cfg)
    f.write_text(json.dumps({"genes": [0.5] * 10}))
    with pytest.raises(GenomeError, match="25 genes"):
        load_genome(f, cfg)
    f.write_text(json.dumps({"genes": [0.5] * 22, "layout": "original"}))
    with pytest.raises(GenomeError, match="--preset original"):
        load_genome(f, cfg)
    f.write_text(json.dumps({"genes": ["a"] * 25}))
    with pytest.raises(GenomeError, match="list of numbers"):
        load_genome(f, cfg)
    with pytest.raises(GenomeError, match="does not exist"):
        load_genome(tmp_path / "none.json", cfg)
