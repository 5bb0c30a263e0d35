"""Run directories that cannot be corrupted: a command either does what it says or changes nothing
and says why in one line (docs/rundir.md). Each defect of the issue that asked for it has a test here:
damaged .npz files, an archive whose arrays disagree, exports that would replace a run's files, the
lock a live run holds, checks that must come before the work, values that were silently accepted, a
video that fails, and the files' mode."""

import json
import os
import signal
import stat
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import given, reject, settings
from hypothesis import strategies as st

from cpgwalk import load_config, simulate
from cpgwalk.cli import main
from cpgwalk.errors import ConfigError
from cpgwalk.evolution.run import evolve

GA = {"ga.population": 8, "ga.generations": 2, "evaluation.duration": 0.3}
QD = {"ga.optimizer": "map-elites", "ga.population": 20, "ga.generations": 3, "evaluation.duration": 0.5,
      "qd.emitters": 2}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A small GA run and a small MAP-Elites run (the issue's runs/ga0 and runs/me1)."""
    root = tmp_path_factory.mktemp("runs")
    evolve(load_config(overrides=GA), seed=0, out_dir=root / "ga0")
    evolve(load_config(overrides=QD), seed=1, out_dir=root / "me1")
    return root


def _copy(src, dst):
    import shutil
    shutil.copytree(src, dst)
    return dst


def _one_line_error(capsys, *words):
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("cpgwalk: error:"), err
    for w in words:
        assert w in err, err
    return err


def _snapshot(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("damage", ["truncated", "empty"])
def test_a_damaged_npz_is_one_line_in_every_command_that_reads_it(runs, tmp_path, capsys, damage):
    run = _copy(runs / "me1", tmp_path / "t")
    for name in ("archive.npz", "checkpoint.npz"):
        data = (runs / "me1" / name).read_bytes()
        (run / name).write_bytes(data[:len(data) // 3] if damage == "truncated" else b"")
    before = _snapshot(run)
    assert main(["archive", str(run)]) == 2
    _one_line_error(capsys, "archive", "archive.npz", "cannot be read")
    assert main(["plot", str(run)]) == 2  # and no figure is written before the archive is read
    _one_line_error(capsys, "archive.npz")
    assert main(["evolve", "--init", str(run), "--out", str(tmp_path / "x"), "--quiet", "--population", "8",
                 "--generations", "1", "--duration", "0.3"]) == 2
    _one_line_error(capsys, "archive.npz")
    assert not (tmp_path / "x").exists()
    assert main(["evolve", "--resume", "--out", str(run), "--quiet", "--no-analysis"]) == 2
    _one_line_error(capsys, "checkpoint", "checkpoint.npz", "cannot be read")
    assert _snapshot(run) == before


def test_a_plain_npy_and_random_bytes_are_refused_in_one_line(tmp_path):
    from cpgwalk.errors import RunDirError
    from cpgwalk.files import read_npz
    np.save(tmp_path / "a.npy", np.zeros(3))
    (tmp_path / "b.npz").write_bytes(np.random.default_rng(0).bytes(3000))
    for path in (tmp_path / "a.npy", tmp_path / "b.npz", tmp_path / "missing.npz"):
        with pytest.raises(RunDirError) as err:
            read_npz(path, "archive")
        assert "\n" not in str(err.value) and str(path) in str(err.value)


@pytest.mark.parametrize("key, value, words", [
    ("fitness", lambda a: a["fitness"][:-1], "fitness of shape"),
    ("cells", lambda a: a["cells"] + 10**6, "outside the grid"),
    ("gait", lambda a: a["gait"][:, :3], "gait of shape"),
    ("descriptors", lambda a: a["descriptors"].astype(np.int64), "floating point"),
    ("bins", lambda a: a["bins"][:1], "axes named"),
])
def test_an_archive_whose_arrays_disagree_is_refused(runs, tmp_path, capsys, key, value, words):
    run = _copy(runs / "me1", tmp_path / "t")
    with np.load(run / "archive.npz") as z:
        arrays = {k: z[k] for k in z.files}
    assert len(arrays["fitness"]) >= 2
    arrays[key] = value(arrays)
    with open(run / "archive.npz", "wb") as fh:
        np.savez(fh, **arrays)
    assert main(["archive", str(run)]) == 2
    _one_line_error(capsys, "inconsistent", words)


def test_exports_never_replace_a_runs_files(runs, tmp_path, capsys):
    ga = _copy(runs / "ga0", tmp_path / "ga0")
    before = _snapshot(ga)
    assert main(["archive", str(runs / "me1"), "--top", "1", "--export", str(ga)]) == 2
    _one_line_error(capsys, "--export", "run directory")
    assert main(["export", "mjcf", "--out", str(ga / "config.toml")]) == 2
    _one_line_error(capsys, "--out", "file of the run directory")
    assert main(["simulate", str(ga), "--duration", "0.3", "--save", str(ga / "history.csv")]) == 2
    _one_line_error(capsys, "--save")
    assert _snapshot(ga) == before
    # a new folder gets every elite and the run's config.toml; a non-empty one is refused
    out = tmp_path / "elites"
    assert main(["archive", str(runs / "me1"), "--top", "2", "--export", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir())[0] == "config.toml" and len(list(out.glob("elite-*.json"))) == 2
    capsys.readouterr()
    assert main(["archive", str(runs / "me1"), "--top", "1", "--export", str(out)]) == 2
    _one_line_error(capsys, "not empty")
    # export mjcf replaces an existing file only with --force
    xml = tmp_path / "walker.xml"
    assert main(["export", "mjcf", "--out", str(xml)]) == 0
    capsys.readouterr()
    assert main(["export", "mjcf", "--out", str(xml), "--set", "ground.mu=0.5"]) == 2
    _one_line_error(capsys, "exists", "--force")
    assert 'friction="1' in xml.read_text()
    assert main(["export", "mjcf", "--out", str(xml), "--set", "ground.mu=0.5", "--force"]) == 0
    assert 'friction="0.5' in xml.read_text()


def test_a_folder_written_whole_or_not_at_all(tmp_path):
    from cpgwalk.files import atomic_folder

    def fill(folder):
        (folder / "a.json").write_text("{}")
        raise RuntimeError("killed midway")
    with pytest.raises(RuntimeError):
        atomic_folder(tmp_path / "out", fill)
    assert list(tmp_path.iterdir()) == []  # neither the folder nor its temporary twin
    atomic_folder(tmp_path / "out", lambda folder: (folder / "a.json").write_text("{}"))
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["a.json"]


def test_a_live_run_holds_its_directory_and_a_killed_one_does_not(tmp_path, capsys):
    run = tmp_path / "live"
    cmd = [sys.executable, "-m", "cpgwalk", "evolve", "--quiet", "--no-analysis", "--population", "8",
           "--generations", "100000", "--duration", "0.5", "--out", str(run)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while not (run / "history.csv").exists() and time.time() < deadline:
            time.sleep(0.01)
        assert (run / "history.csv").exists()
        before = (run / "config.toml").read_text()
        assert main(["evolve", "--force", "--out", str(run), "--quiet", "--population", "4", "--generations", "1",
                     "--duration", "0.3"]) == 2
        _one_line_error(capsys, "in use", f"process {proc.pid}")
        assert main(["evolve", "--resume", "--out", str(run), "--quiet"]) == 2
        _one_line_error(capsys, "in use")
        assert (run / "config.toml").read_text() == before
        assert proc.poll() is None  # still running, undisturbed
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    # the system dropped the killed run's lock: --force (and --resume) go ahead
    assert main(["evolve", "--force", "--out", str(run), "--quiet", "--no-analysis", "--population", "4",
                 "--generations", "1", "--duration", "0.3"]) == 0
    assert len((run / "history.csv").read_text().splitlines()) == 2


def test_a_run_killed_before_its_first_generation_resumes_from_its_seed(tmp_path):
    cfg = load_config(overrides=GA)
    whole = evolve(cfg, seed=3, out_dir=tmp_path / "whole")
    run = tmp_path / "early"
    evolve(cfg, seed=3, out_dir=run)
    for name in ("checkpoint.npz", "history.csv", "best.json"):  # as if killed in generation 0
        (run / name).unlink()
    resumed = evolve(None, out_dir=run, resume=True)
    assert [r["best"] for r in resumed.history] == [r["best"] for r in whole.history]
    assert np.array_equal(resumed.best_genes, whole.best_genes)


def test_the_body_ranges_are_checked_before_any_work(tmp_path, capsys):
    out = tmp_path / "body"
    started = time.perf_counter()
    assert main(["evolve", "--set", "genome.body=true", "--set", "genome.body_l2_range=[0.1, 5.0]", "--out",
                 str(out), "--quiet", "--population", "8", "--generations", "1", "--duration", "0.3"]) == 2
    _one_line_error(capsys, "genome.body_l2_range", "longest")
    assert not out.exists() and time.perf_counter() - started < 10


@settings(max_examples=25, deadline=None)
@given(body=st.booleans(), l1_hi=st.floats(0.07, 0.3), l2_hi=st.floats(0.08, 0.3))
def test_every_body_an_accepted_genome_can_evolve_is_a_valid_configuration(body, l1_hi, l2_hi):
    from cpgwalk.cpg.genome import evolved_config
    over = {"genome.body": body, "genome.body_l1_range": [0.06, l1_hi], "genome.body_l2_range": [0.07, l2_hi],
            "start.hip_height": 0.7}
    try:
        cfg = load_config(overrides=over)
    except ConfigError:
        reject()  # an example the configuration refuses is not one (Hypothesis fails when it rejects all)
    import itertools
    for corner in itertools.product((0.0, 1.0), repeat=6 if body else 0):  # every corner of the body genes
        genes = np.concatenate([np.full(cfg.n_genes - len(corner), 0.5), corner])
        evolved_config(genes, cfg)  # raises if the evolved body's configuration is invalid


def test_vary_ranges_are_checked_at_every_condition_set_they_can_draw(tmp_path, capsys):
    out = tmp_path / "sa"
    assert main(["evolve", "--set", "evaluation.score_after=0.3", "--set", "vary.conditions=2", "--set",
                 "vary.hold=[0.1, 0.5]", "--duration", "0.6", "--out", str(out), "--quiet"]) == 2
    _one_line_error(capsys, "vary.hold", "0.5", "score_after")
    assert not out.exists()
    # with more than one range varied, the condition set is named whole
    with pytest.raises(ConfigError, match=r"together: with vary.slope at -1, vary.hold at 0.5 .*score_after"):
        load_config(overrides={"vary.conditions": 2, "vary.hold": [0.1, 0.5], "vary.slope": [-1.0, 1.0],
                               "evaluation.score_after": 0.3, "evaluation.duration": 0.6})


@settings(max_examples=30, deadline=None)
@given(hold=st.tuples(st.floats(0.0, 0.9), st.floats(0.0, 0.9)), score=st.floats(0.0, 0.8),
       slope=st.tuples(st.floats(-10, 10), st.floats(-10, 10)), split=st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
       generation=st.integers(0, 30))
def test_every_condition_set_an_accepted_vary_draws_is_a_valid_configuration(hold, score, slope, split, generation):
    from cpgwalk.config import check_scorable
    from cpgwalk.evaluation.vary import condition_config, draw_conditions
    over = {"evaluation.duration": 1.0, "evaluation.score_after": score, "vary.conditions": 6,
            "vary.hold": sorted(hold), "vary.slope": sorted(slope), "vary.hip_split": sorted(split),
            "vary.widen_generations": 20}
    try:
        cfg = load_config(overrides=over)
        check_scorable(cfg)
    except ConfigError:
        reject()
    for drawn in draw_conditions(cfg, 5, generation):  # the real draws: none may fail after the start
        check_scorable(condition_config(cfg, drawn))


def test_values_that_were_silently_accepted_are_refused(runs, tmp_path, capsys):
    ga = runs / "ga0"
    assert main(["evolve", "--resume", "--out", str(ga), "--seed", "5", "--quiet"]) == 2
    _one_line_error(capsys, "--seed 5", "seed 0")
    assert main(["evolve", "--resume", "--out", str(ga), "--duration", "0.4", "--quiet"]) == 2
    err = _one_line_error(capsys, "evaluation.duration = 0.4", "0.3")
    assert "more" not in err  # only the key that differs is named
    for where, words in [("slip=yes", "slip is a number"), ("fitness<nan", "not nan"),
                         ("slip=>0.01", "operator '=>'"), ("fell=1", "yes or no")]:
        assert main(["archive", str(runs / "me1"), "--where", where]) == 2
        _one_line_error(capsys, words)
    with pytest.raises(ConfigError, match="select.battery"):
        load_config(overrides={"select.battery": "bounds"})
    out = tmp_path / "held"
    assert main(["evolve", "--set", "start.hold=0.5", "--duration", "0.5", "--out", str(out), "--quiet"]) == 2
    _one_line_error(capsys, "start.hold", "nothing to score")
    assert not out.exists()
    assert main(["evolve", "--set", "vary.conditions=2", "--set", "vary.hold=[0.1, 0.5]", "--duration", "0.5",
                 "--out", str(out), "--quiet"]) == 2
    _one_line_error(capsys, "vary.hold", "nothing to score")
    # a configuration held all along is still one to simulate (the body at rest)
    held = simulate(np.full(25, 0.5), load_config(overrides={"start.hold": 0.5, "evaluation.duration": 0.5}))
    assert not held.fell


def test_score_from_touchdown_beyond_any_touchdown_count_is_refused():
    # 0.8 s after the hold: each foot at most floor(0.8 / 0.15) + 1 = 6 touchdowns, 12 in all
    base = {"evaluation.duration": 1.0, "start.hold": 0.2}
    load_config(overrides={**base, "evaluation.score_from_touchdown": 12})
    with pytest.raises(ConfigError, match="at most 12"):
        load_config(overrides={**base, "evaluation.score_from_touchdown": 13})


def test_the_touchdown_bound_holds_for_real_gaits():
    from cpgwalk import evaluate
    from cpgwalk.config import max_touchdowns
    from cpgwalk.core.step import DESCRIPTORS
    cfg = load_config(overrides={"evaluation.duration": 2.0})
    genes = np.random.default_rng(0).random((64, cfg.n_genes))
    touchdowns = evaluate(genes, cfg).descriptors[:, DESCRIPTORS.index("touchdowns")]
    assert np.nanmax(touchdowns) <= max_touchdowns(cfg.evaluation.duration - cfg.start.hold)


def test_a_failed_video_is_an_error_and_leaves_no_file(tmp_path):
    # in a process of its own, so that MuJoCo's GL backend is chosen for it (MUJOCO_GL=egl); libx264 with
    # yuv420p needs an even size: the real ffmpeg refuses 361 rows
    video = tmp_path / "walk.mp4"
    code = ("import sys; from cpgwalk import load_config, networks; from cpgwalk.mujoco.video import run_with_video; "
            "run_with_video(networks.original_best(), load_config(overrides={'evaluation.duration': 0.3}), "
            "sys.argv[1], height=361)")
    proc = subprocess.run([sys.executable, "-c", code, str(video)], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MUJOCO_GL": "egl"})
    assert proc.returncode != 0 and "ffmpeg could not write the video" in proc.stderr, proc.stderr[-2000:]
    assert list(tmp_path.iterdir()) == []
    proc = subprocess.run([sys.executable, "-m", "cpgwalk", "mujoco", "--network", "original-best", "--duration",
                           "0.3", "--video", "/proc/x.mp4"], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MUJOCO_GL": "egl"})
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "/proc/x.mp4" in proc.stderr


@pytest.mark.parametrize("mask", [0o022, 0o027])
def test_files_are_written_with_the_process_umask(tmp_path, mask):
    old = os.umask(mask)
    try:
        evolve(load_config(overrides={**GA, "ga.generations": 1}), seed=0, out_dir=tmp_path / "run")
        assert main(["archive", str(tmp_path / "run")]) == 2  # not a QD run: nothing written
        from cpgwalk.files import atomic_folder
        atomic_folder(tmp_path / "export", lambda f: (f / "a.json").write_text("{}"))
    finally:
        os.umask(old)
    for path in [*(tmp_path / "run").iterdir(), tmp_path / "export" / "a.json"]:
        if path.name != ".lock":
            assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask, path
    assert stat.S_IMODE((tmp_path / "export").stat().st_mode) == 0o777 & ~mask


def test_archive_names_a_missing_folder_and_a_two_stage_runs_first_stage(tmp_path, capsys):
    assert main(["archive", str(tmp_path / "missing")]) == 2
    _one_line_error(capsys, "does not exist")
    run = tmp_path / "staged"
    over = {**QD, "incremental.generations": 1, "incremental.min_touchdowns": 0, "incremental.min_distance": 0.0,
            "vary.conditions": 1, "vary.slope": [-1.0, 1.0]}
    evolve(load_config(overrides=over), seed=0, out_dir=run)
    assert main(["archive", str(run)]) == 2
    _one_line_error(capsys, "two stages", str(run / "stage1"))
    assert main(["archive", str(run / "stage1")]) == 0
    json.loads((run / "seeds.json").read_text())
