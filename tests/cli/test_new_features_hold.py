"""The new features hold like the old (issue 48): each defect found by trying bad or adversarial inputs as a
new user would, through the entry point (`cpgwalk.cli.main`): the command either does what it says, or
changes nothing and says why in one line."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cpgwalk.cli import main
from cpgwalk.envs.policy import MlpPolicy

TINY = ["--population", "10", "--generations", "2", "--duration", "0.5", "--quiet", "--no-analysis"]


def one_line_error(capsys, *words: str) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("cpgwalk: error:") and err.count("\n") == 0, err
    for w in words:
        assert w in err, err
    return err


@pytest.fixture(scope="module")
def ga_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ga") / "ga"
    assert main(["evolve", *TINY, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def me_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("me") / "me"
    assert main(["evolve", *TINY, "--optimizer", "map-elites", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def two_stage_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("inc") / "inc"
    assert main(["evolve", *TINY, "--set", "incremental.generations=2", "--set", "vary.conditions=1",
                 "--set", "vary.slope=[-1, 1]", "--out", str(out)]) == 0
    return out


# --- policy files: the reader of archives and checkpoints ----------------------------------------------------

def _policy(tmp_path: Path) -> tuple[Path, dict]:
    rng = np.random.default_rng(0)
    good = MlpPolicy([(rng.normal(size=(4, 25)), np.zeros(4)), (rng.normal(size=(12, 4)), np.zeros(12))],
                     meta={"env": "cpgwalk/FiveLinkCPG-v0"})
    path = tmp_path / "good.npz"
    good.save(path)
    return path, dict(np.load(path))


def _crafted_header(path: Path, fields: dict) -> None:
    """An .npz whose W1 header declares a (12, 4e7) matrix but holds 3 MB: np.load would allocate 3.8 GB."""
    np.savez(path, **fields)
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    data = np.zeros((12, 40_000), dtype=np.float64)
    header = {"descr": "<f8", "fortran_order": False, "shape": (12, 40_000_000)}
    import io
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    members["W1.npy"] = b"\x93NUMPY\x01\x00" + buf.getvalue()[8:] + data.tobytes()
    with zipfile.ZipFile(path, "w") as z:
        for name, content in members.items():
            z.writestr(name, content)


@pytest.mark.parametrize("case, words", [
    ("truncated", "truncated"),
    ("flipped byte", "cannot be read"),
    ("np.save file", "single .npy"),
    ("string weights", "real numbers"),
    ("complex weights", "real numbers"),
    ("declares a huge matrix", "declares a (12, 40000000) array"),
    ("text file", "not an .npz file"),
    ("tau_range 1e6", "tau_range"),
])
def test_a_bad_policy_file_is_one_line(case, words, tmp_path, capsys):
    good, fields = _policy(tmp_path)
    bad = tmp_path / "bad.npz"
    raw = good.read_bytes()
    if case == "truncated":
        bad.write_bytes(raw[: len(raw) // 2])
    elif case == "flipped byte":
        # a byte inside W0's data: the member's CRC no longer matches
        at = raw.index(b"W0.npy", 0) + 200
        bad.write_bytes(raw[:at] + bytes([raw[at] ^ 0xFF]) + raw[at + 1:])
    elif case == "np.save file":
        with open(bad, "wb") as fh:
            np.save(fh, fields["W0"])
    elif case == "string weights":
        np.savez(bad, **{**fields, "W0": fields["W0"].astype(str)})
    elif case == "complex weights":
        np.savez(bad, **{**fields, "W0": fields["W0"] + 1j})
    elif case == "declares a huge matrix":
        _crafted_header(bad, fields)
    elif case == "text file":
        bad.write_text("W0 = [[1, 2], [3, 4]]\n")
    elif case == "tau_range 1e6":
        np.savez(bad, **{**fields, "meta": np.array(json.dumps({"tau_range": 1e6}))})
    with _no_warning():
        code = main(["analyze", "--preset", "original", "--network", "original-best", "--duration", "0.3",
                     "--no-slopes", "--no-stability", "--no-pushes", "--no-roughness", "--no-courses",
                     "--policy", str(bad)])
    assert code == 2
    one_line_error(capsys, words)


class _no_warning:
    """No warning escapes (a ComplexWarning, an overflow)."""

    def __enter__(self):
        import warnings
        self._catch = warnings.catch_warnings(record=True)
        self.caught = self._catch.__enter__()
        warnings.simplefilter("always")
        return self

    def __exit__(self, *exc):
        self._catch.__exit__(*exc)
        assert not self.caught, [str(w.message) for w in self.caught]
        return False


# --- the environments check as the CLI checks ------------------------------------------------------------------

def test_the_environments_refuse_what_the_cli_refuses():
    import gymnasium

    import cpgwalk.envs as envs
    from cpgwalk.errors import ConfigError
    cpg = envs.FiveLinkCpgEnv(network="original-best", preset="original", overrides={"evaluation.duration": 1.0})
    for conditions, words in (({"hold": 100}, "start.hold"), ({"rough": -1}, "rough"), ({"hold": -1}, "vary.hold"),
                              ({"slope": 90}, "vary.slope")):
        with pytest.raises(ConfigError, match=words) as info:
            cpg.reset(options={"conditions": conditions})
        assert "\n" not in str(info.value)
    for make in (lambda o: envs.FiveLinkEnv(preset="original", overrides=o),
                 lambda o: envs.FiveLinkCpgEnv(network="original-best", preset="original", overrides=o)):
        with pytest.raises(ConfigError, match="start.hold"):
            make({"start.hold": 20, "evaluation.duration": 1.0})
    plain = gymnasium.make(envs.ENV_ID, preset="original", overrides={"evaluation.duration": 1.0}).unwrapped
    for options in ({"conditions": {"slope": 3}}, {"foo": 1}):
        with pytest.raises(ConfigError, match="reset options"):
            plain.reset(options=options)
    vec = envs.FiveLinkVectorEnv(num_envs=2, preset="original", overrides={"evaluation.duration": 1.0})
    with pytest.raises(ConfigError, match="reset options"):
        vec.reset(options={"foo": 1})


def test_an_infinite_action_is_clipped_as_a_large_one():
    import cpgwalk.envs as envs
    results = []
    for big in (np.inf, 1e9):
        env = envs.FiveLinkEnv(preset="original", overrides={"evaluation.duration": 1.0})
        env.reset(seed=0)
        for _ in range(30):
            obs, reward, terminated, truncated, info = env.step(np.array([big, -big, big, -big]))
            if terminated or truncated:
                break
        results.append((obs.tolist(), reward, terminated, info["t"]))
    assert results[0] == results[1]


# --- --force, --resume and seeds --------------------------------------------------------------------------------

def test_force_replaces_only_a_run_directory(me_run, tmp_path, capsys):
    export = tmp_path / "export"
    assert main(["archive", str(me_run), "--top", "1", "--export", str(export)]) == 0
    capsys.readouterr()
    held = sorted(p.name for p in export.iterdir())
    assert main(["evolve", *TINY, "--out", str(export), "--force"]) == 2
    one_line_error(capsys, "--force refuses", str(export))
    assert sorted(p.name for p in export.iterdir()) == held
    # a run directory with what the commands write into it (plot's figures) is still one
    import shutil
    run = tmp_path / "run"
    shutil.copytree(me_run, run)
    assert main(["plot", str(run)]) == 0
    capsys.readouterr()
    assert main(["evolve", *TINY, "--out", str(run), "--force"]) == 0
    assert not (run / "evolution.png").exists() and (run / "best.json").exists()


def test_a_stage_is_forced_or_resumed_only_with_its_run(two_stage_run, capsys):
    history = (two_stage_run / "history.csv").read_text()
    for flag in ("--force", "--resume"):
        assert main(["evolve", *TINY, "--out", str(two_stage_run / "stage1"), flag]) == 2
        one_line_error(capsys, "is a stage of the run", "--out " + str(two_stage_run))
    assert main(["evolve", "--resume", "--out", str(two_stage_run), "--quiet", "--no-analysis"]) == 0
    assert (two_stage_run / "history.csv").read_text() == history


def test_a_seed_a_checkpoint_cannot_hold_is_refused(tmp_path, capsys):
    out = tmp_path / "big-seed"
    assert main(["evolve", *TINY, "--seed", str(2**64), "--out", str(out)]) == 2
    one_line_error(capsys, "--seed", "2^63")
    assert not out.exists()


def test_resume_mends_a_finished_runs_truncated_archive_and_history(me_run, tmp_path, capsys):
    import shutil

    from cpgwalk.evolution.qd import load_archive
    from cpgwalk.evolution.rundir import read_history
    run = tmp_path / "me"
    shutil.copytree(me_run, run)
    archive, history = (run / "archive.npz").read_bytes(), (run / "history.csv").read_text()
    (run / "archive.npz").write_bytes(archive[: len(archive) // 3])
    (run / "history.csv").write_text(history[: len(history) // 2])
    assert main(["evolve", "--resume", "--out", str(run), "--quiet", "--no-analysis"]) == 0
    assert (run / "history.csv").read_text() == history
    mended, kept = load_archive(run / "archive.npz"), load_archive(me_run / "archive.npz")
    assert mended.keys() == kept.keys() and all(np.array_equal(mended[k], kept[k]) for k in kept)
    assert len(read_history(run)) == 2


def test_plot_refuses_an_empty_history(ga_run, tmp_path, capsys):
    import shutil
    run = tmp_path / "ga"
    shutil.copytree(ga_run, run)
    text = (run / "history.csv").read_text()
    (run / "history.csv").write_text(text.splitlines()[0] + "\n")
    assert main(["plot", str(run), "--out", str(tmp_path / "fig")]) == 2
    one_line_error(capsys, "no generation")
    assert not (tmp_path / "fig.png").exists()


def test_an_empty_out_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["evolve", *TINY, "--out", ""]) == 2
    one_line_error(capsys, "--out ''")
    assert not (tmp_path / "runs").exists()


# --- checks missing or late ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("args, words", [
    # by hand: 1000000 candidates x 1000 generations x (1 s warm-up + 40 s) / 1e-5 s = 4.1e15 steps, at
    # 20 ns a step on 2 threads 475 days
    (["--population", "1000000", "--generations", "1000", "--set", "evaluation.duration=40", "--threads", "2"],
     ["ga.population = 1000000 x 1000 generations", "days"]),
    (["--set", "objective.push_impulse=0.05", "--set", "objective.push_time=0.3", "--set", "objective.push_count=3",
      "--set", "objective.push_interval=1e-7"], ["objective.push_interval", "time step"]),
    (["--set", "objective.push_impulse=0.05", "--set", "objective.push_time=0.3",
      "--set", "objective.push_count=1000000000", "--set", "objective.push_interval=1e-5"],
     ["objective.push_count"]),
    (["--set", "vary.conditions=1", "--set", "vary.slope=[-1, 1]", "--set", "select.battery=bounds",
      "--set", "select.candidates=run"], ["select.candidates", "incremental.generations"]),
])
def test_a_run_that_cannot_finish_or_has_no_effect_is_refused_up_front(args, words, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["evolve", *TINY, *args, "--out", str(out)]) == 2
    one_line_error(capsys, *words)
    assert not out.exists()


def test_slopes_checks_every_slope_before_it_simulates(capsys, monkeypatch):
    import cpgwalk.analysis.stats as stats
    walked = []
    monkeypatch.setattr(stats, "terrain_sweep", lambda *a, **k: walked.append(a) or [])  # counts the sweeps run
    assert main(["slopes", "--preset", "original", "--from", "-40", "--to", "50", "--step", "10",
                 "--out", "/nonexistent/x"]) == 2
    one_line_error(capsys, "50")
    assert walked == []  # refused before any of the nine slopes was walked


# --- files overwritten without --force ------------------------------------------------------------------------------

@pytest.mark.parametrize("argv, flag", [
    (["simulate", "--preset", "original", "--duration", "0.2", "--save", "{f}.csv"], "--save"),
    (["gait", "--preset", "original", "--duration", "0.2", "--out", "{f}"], "--out"),
    (["hardware", "--preset", "original", "--duration", "0.2", "--dry-run", "{f}.csv"], "--dry-run"),
    (["mujoco", "--preset", "original", "--duration", "0.2", "--video", "{f}.mp4"], "--video"),
])
def test_an_existing_output_file_is_replaced_only_with_force(argv, flag, tmp_path, capsys):
    stem = tmp_path / "out"
    argv = [a.replace("{f}", str(stem)) for a in argv]
    target = Path(next(a for a in argv if a.startswith(str(stem))))
    if flag == "--out":
        target = target.with_suffix(".png")
    target.write_text("keep me")
    assert main(argv) == 2
    one_line_error(capsys, flag, "exists", "--force")
    assert target.read_text() == "keep me"


def test_simulate_save_with_force_replaces_the_file(tmp_path, capsys):
    out = tmp_path / "walk.csv"
    out.write_text("old")
    assert main(["simulate", "--preset", "original", "--duration", "0.2", "--save", str(out), "--force"]) == 0
    assert out.read_text().startswith("t,")


# --- archives and messages ------------------------------------------------------------------------------------------

def test_an_archive_with_two_elites_in_one_cell_is_refused(me_run, tmp_path, capsys):
    import shutil
    run = tmp_path / "me"
    shutil.copytree(me_run, run)
    with np.load(run / "archive.npz") as z:
        a = {k: z[k] for k in z.files}
    a["cells"][1] = a["cells"][0]
    np.savez(run / "archive.npz", **a)
    assert main(["archive", str(run)]) == 2
    one_line_error(capsys, f"cell {int(a['cells'][0])} holds 2 elites")
    assert main(["archive", str(run), "--export", str(tmp_path / "exp")]) == 2
    one_line_error(capsys, "holds 2 elites")
    assert not (tmp_path / "exp").exists()


@pytest.mark.parametrize("change, words", [
    ({"layout": "nosuch"}, ["layout 'nosuch'", "allowed"]),
    ({"preset": "nosuch"}, ["preset 'nosuch'", "allowed"]),
    ({"genes_at_0": 7.5}, ["gene value 7.5 "]),
])
def test_a_genome_file_naming_what_cpgwalk_does_not_have_is_told_so(ga_run, change, words, tmp_path, capsys):
    doc = json.loads((ga_run / "best.json").read_text())
    if "genes_at_0" in change:
        doc["genes"][0] = change["genes_at_0"]
    else:
        doc.update(change)
    path = tmp_path / "genome.json"
    path.write_text(json.dumps(doc))
    assert main(["simulate", str(path), "--duration", "0.2"]) == 2
    err = one_line_error(capsys, *words)
    assert "np.float64" not in err and "--set genome.layout=nosuch" not in err
