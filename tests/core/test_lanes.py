"""The SIMD population kernel against the scalar one, and the vectorisable sin/cos against libm.

The population kernel (`cpgwalk.core.lanes`) and `simulate`'s scalar `run_one` are separate
compiled loops built from the same step arithmetic; they must agree bit for bit for every
individual, wherever it sits among the lanes, whatever the group and thread counts.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

from cpgwalk import evaluate, load_config, simulate
from cpgwalk.core.lanes import LANES
from cpgwalk.core.trig import sincos

ROUGH = {"terrain.slope": 2.0, "terrain.fourier_a": [0.01, 0.004], "terrain.fourier_b": [0.0, 0.006],
         "terrain.step_x": [0.3, 0.8], "terrain.step_height": [0.015, -0.01], "terrain.ramp_x": [0.2, 0.6],
         "terrain.ramp_slope": [4.0, 0.5]}


def _population(cfg, n, seed):
    """Random genomes (mostly falls at all times) plus extremes (divergence, saturation)."""
    genes = np.random.default_rng(seed).random((n, cfg.n_genes))
    genes[3] = 1.0
    genes[7] = 0.0
    return genes


def _same(a, b):
    return a == b or (np.isnan(a) and np.isnan(b))


@pytest.mark.parametrize("preset", ["paper", "original"])
@pytest.mark.parametrize("terrain", ["flat", "rough"])
def test_population_kernel_equals_scalar_simulation_bit_for_bit(preset, terrain):
    overrides = {"evaluation.duration": 0.8, "cpg.warmup": 0.05, "start.hold": 0.05}
    if terrain == "rough":
        overrides.update(ROUGH)
    cfg = load_config(preset=preset, overrides=overrides)
    n = 2 * LANES + 5  # lanes refilled, and a partly idle last round
    genes = _population(cfg, n, seed=11)
    batch = evaluate(genes, cfg, threads=2)
    assert 0 < batch.fell.sum() < n  # both outcomes occur
    assert len(set(np.round(batch.t_end, 6))) > 3  # ends at many different steps
    for i in range(n):
        one = simulate(genes[i], cfg)
        assert _same(one.fitness, batch.fitness[i]), (i, one.fitness, batch.fitness[i])
        assert one.fell == batch.fell[i] and one.t_end == batch.t_end[i] and one.hip_y_max == batch.hip_y_max[i]
        # the gait descriptors too, accumulated step by step in both kernels
        assert np.array_equal(list(one.descriptors.values()), batch.descriptors[i], equal_nan=True), i


def test_lane_gait_counters_equal_counted_step_by_step():
    """The lane kernel counts touchdowns, bounces and stance only at the steps where a contact changes
    (`lanerows.count_events`); `step.counted`, the scalar kernels' form, counts every step. Both on
    contact sequences made to be hard: chatter (1-step spells), swings just below and at the touchdown
    threshold, both feet changing at once, a start in the air; every counter equal after every step. And
    the plane stage's change test (against the contact before the step) flags the same steps."""
    from cpgwalk.core import lanerows
    from cpgwalk.core.layout import BODY_FIELDS
    from cpgwalk.core.step import BodyState, counted, counters_start, posture_terms

    min_swing = 5.0
    rng = np.random.default_rng(7)
    for trial in range(40):
        n = 400
        # spells of random lengths around the threshold, per foot
        feet = []
        for _ in range(2):
            seq, on = [], bool(rng.integers(2))
            while len(seq) < n:
                seq += [on] * int(rng.choice([1, 2, 4, 5, 6, 20]))
                on = not on
            feet.append(seq[:n])
        if trial % 2:
            feet[1] = feet[0]  # both feet change at the same steps
        s = np.zeros(lanerows.CONN_W + 2 * lanerows.LANES)
        lanerows.start_counters(s, 0)
        c = counters_start()
        for t in range(n):
            values = dict.fromkeys(BODY_FIELDS, 0.0)
            values.update(contact_r=feet[0][t], contact_l=feet[1][t], hip_y=0.2 + 0.01 * np.sin(t),
                          theta1=0.3 * np.cos(0.1 * t))
            st = BodyState(**values)
            held = t < 3
            c = counted(c, st, 0.01, held, min_swing)
            changed = lanerows.contact_changed(s[lanerows.SEEN_R], s[lanerows.SEEN_L], st)
            # the plane stage's form of the test (no load): the contact differs from the step before; a first
            # step it counts as changed, whatever the seen form says (`_count_events` then changes nothing)
            before = (s[lanerows.CONTACT_R], s[lanerows.CONTACT_L])
            assert t == 0 or bool(changed) == (before != (float(feet[0][t]), float(feet[1][t]))), (trial, t)
            s[lanerows.CONTACT_R], s[lanerows.CONTACT_L] = float(feet[0][t]), float(feet[1][t])
            s[lanerows.HIP_HEIGHT_SUM], s[lanerows.TILT_MAX] = posture_terms(
                s[lanerows.HIP_HEIGHT_SUM], s[lanerows.TILT_MAX], st.hip_y, st.theta1, 0.01, held)
            s[lanerows.STEP] = t + 1.0
            if changed:
                lanerows.count_events(s, 1, min_swing)
            assert tuple(lanerows.lane_counters(s, 0)) == tuple(c), (trial, t)
        assert c.touchdowns > 0 and c.stance > 0


def test_population_kernel_equals_scalar_for_walkers_descriptors():
    """Walkers (the stored network, perturbed): many touchdowns and bounces, the descriptors bit for bit."""
    from cpgwalk import networks
    from cpgwalk.core.step import DESCRIPTORS
    from cpgwalk.cpg.genome import encode_network

    for terrain in ({}, {"terrain.slope": 1.0, "terrain.fourier_a": [0.004], "terrain.fourier_b": [0.002]}):
        cfg = load_config(preset="original", overrides={"evaluation.duration": 2.0, **terrain})
        base = encode_network(networks.original_best(), cfg)
        genes = np.clip(base + np.random.default_rng(4).normal(0, 0.01, (LANES + 4, base.size)), 0, 1)
        batch = evaluate(genes, cfg, threads=2)
        assert np.median(batch.descriptors[:, DESCRIPTORS.index("touchdowns")]) >= 2
        for i in range(len(genes)):
            one = simulate(genes[i], cfg)
            assert np.array_equal(list(one.descriptors.values()), batch.descriptors[i], equal_nan=True), i


@pytest.mark.parametrize("template", [
    # a self-connection, a pair listed twice, neurons with 0..3 inputs
    [["RH-F", "RH-F", "w1"], ["RH-F", "LK-E", "w2"], ["LK-E", "RH-F", "w8"], ["RH-F", "LK-E", "w2"],
     ["RK-E", "RK-F", "w"], ["RK-F", "RK-E", "w"], ["LH-F", "RH-E", "w5"]],
    [],
])
def test_population_kernel_equals_scalar_for_other_templates(template, tmp_path, monkeypatch):
    monkeypatch.setenv("CPGWALK_KERNEL_DIR", str(tmp_path))
    cfg = load_config(overrides={"evaluation.duration": 0.6, "cpg.warmup": 0.05, "cpg.template": template})
    genes = _population(cfg, LANES + 3, seed=2)
    batch = evaluate(genes, cfg, threads=2)
    for i in range(len(genes)):
        one = simulate(genes[i], cfg)
        assert _same(one.fitness, batch.fitness[i]) and one.t_end == batch.t_end[i], i
    generated = list(tmp_path.glob("cpgwalk_cpg_*.py"))
    assert len(generated) == 1 and ("(none)" if not template else "0<-0") in generated[0].read_text()


def test_generated_kernels_fall_back_to_a_temporary_folder(tmp_path, monkeypatch):
    from cpgwalk.core import cpgcode
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("CPGWALK_KERNEL_DIR", str(blocker / "kernels"))  # under a file: cannot be made
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    folder = cpgcode._folder()
    assert folder.is_dir() and not folder.is_relative_to(tmp_path)


def test_results_do_not_depend_on_lane_group_or_threads():
    cfg = load_config(overrides={"evaluation.duration": 0.5, "cpg.warmup": 0.05})
    genes = _population(cfg, 3 * LANES, seed=5)
    whole = evaluate(genes, cfg, threads=1)
    shuffled = np.random.default_rng(0).permutation(len(genes))
    other = evaluate(genes[shuffled], cfg, threads=2)
    for name in ("fitness", "fell", "t_end", "hip_y_max", "descriptors"):
        assert np.array_equal(getattr(whole, name)[shuffled], getattr(other, name), equal_nan=name != "fell")
    # one or two individuals run on exactly as many lanes (the scalar code of the stages' loops)
    for few in (1, 2):
        alone = evaluate(genes[:few], cfg, threads=1)
        for name in ("fitness", "fell", "t_end", "hip_y_max", "descriptors"):
            assert np.array_equal(getattr(alone, name), getattr(whole, name)[:few], equal_nan=name != "fell"), name


VECTOR_WIDTH_CHECK = r"""
import sys
import numpy as np
from cpgwalk import evaluate, load_config
from cpgwalk.core.simd import wide_vectors_in_use
cfg = load_config(overrides={"evaluation.duration": 0.4, "cpg.warmup": 0.05})
res = evaluate(np.random.default_rng(5).random((40, cfg.n_genes)), cfg, threads=1)
np.save(sys.argv[1], np.stack([res.fitness, res.t_end, res.hip_y_max]))
print(wide_vectors_in_use())
"""


def _has_avx512():
    import llvmlite.binding as llvm
    return bool(llvm.get_host_cpu_features().get("avx512f"))


@pytest.mark.slow
def test_vector_width_does_not_change_results(tmp_path):
    outs = []
    for width in ("256", "widest"):
        env = dict(os.environ, CPGWALK_VECTOR_WIDTH=width)
        env.pop("NUMBA_CPU_FEATURES", None)
        path = tmp_path / f"{width}.npy"
        res = subprocess.run([sys.executable, "-c", VECTOR_WIDTH_CHECK, str(path)], env=env, capture_output=True,
                             text=True, timeout=600)
        assert res.returncode == 0, res.stderr[-2000:]
        outs.append(np.load(path))
        wide = res.stdout.strip() == "True"
        assert wide == (width != "256" and _has_avx512())
    assert np.array_equal(outs[0], outs[1], equal_nan=True)


def test_sincos_agrees_with_libm():
    x = np.concatenate([np.random.default_rng(1).uniform(-100.0, 100.0, 20000),
                        np.linspace(-7.0, 7.0, 20001), [0.0, -0.0, 1e-300, np.pi / 4, np.pi / 2, np.pi, 1e5]])
    got = np.array([sincos(v) for v in x])
    ulp_sin = np.abs(got[:, 0] - np.sin(x)) / np.spacing(np.maximum(np.abs(np.sin(x)), 1e-300))
    ulp_cos = np.abs(got[:, 1] - np.cos(x)) / np.spacing(np.abs(np.cos(x)))
    # within 2 ulp of libm where the value is not tiny; absolute error below 1e-16 everywhere
    big = np.abs(np.sin(x)) > 1e-3
    assert ulp_sin[big].max() <= 2.0 and ulp_cos[np.abs(np.cos(x)) > 1e-3].max() <= 2.0
    assert np.abs(got[:, 0] - np.sin(x)).max() < 2e-16 and np.abs(got[:, 1] - np.cos(x)).max() < 2e-16
    assert all(np.isnan(sincos(v)).all() for v in (np.nan, np.inf, -np.inf))


def test_fma_rounds_once_compiled_and_in_python():
    from fractions import Fraction

    from numba import njit

    from cpgwalk.core.fused import fma

    compiled = njit(lambda a, b, c: fma(a, b, c))
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(2, 3000)) * 10.0 ** rng.integers(-150, 150, (2, 3000))
    c = np.where(rng.random(3000) < 0.3, -a * b, rng.normal(size=3000) * 10.0 ** rng.integers(-150, 150, 3000))
    for x, y, z in zip(a, b, c, strict=True):
        exact = Fraction(x) * Fraction(y) + Fraction(z)
        want = float(exact)  # the exact value, rounded once
        assert compiled(x, y, z) == want and fma(x, y, z) == want, (x, y, z)
    assert compiled(0.1, 10.0, -1.0) == 2.0 ** -54 != 0.1 * 10.0 - 1.0  # the product's rounding error
    for special in ((np.inf, 0.0, 1.0), (np.inf, 1.0, -np.inf), (1e300, 1e300, -np.inf), (np.nan, 1.0, 1.0)):
        got, py = compiled(*special), fma(*special)
        assert (got == py) or (np.isnan(got) and np.isnan(py)), special
    assert fma(1e300, 1e300, -np.inf) == -np.inf and np.isnan(fma(np.inf, 0.0, 1.0))


def test_an_edit_of_any_core_source_recompiles_the_cached_kernels(tmp_path):
    # a copy of the package: core.body.leg_points inlines trig.sincos from another file; Numba alone keys
    # its cache on body.py, and would load the stale machine code after trig.py changes
    import shutil
    from pathlib import Path

    import cpgwalk
    shutil.copytree(Path(cpgwalk.__file__).parent, tmp_path / "cpgwalk", ignore=shutil.ignore_patterns("__pycache__"))
    code = "from cpgwalk.core.body import leg_points; print(repr(leg_points(0.09, 0.1, 0.3, 3.0, 0.5)[0]))"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}

    def run() -> str:
        res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                             timeout=300, env=env)
        assert res.returncode == 0, res.stderr[-2000:]
        return res.stdout.strip()
    first = run()
    assert list((tmp_path / "cpgwalk" / "core" / "__pycache__").glob("body.leg_points-*.nbi"))  # cached on disk
    assert run() == first  # loaded from the cache: the same
    trig = tmp_path / "cpgwalk" / "core" / "trig.py"
    text = trig.read_text()
    assert "_S1 = -1.66666666666666324348e-01" in text
    trig.write_text(text.replace("_S1 = -1.66666666666666324348e-01", "_S1 = -1.9e-01"))
    assert run() != first  # recompiled with the edited sine kernel
