"""`cpgwalk repertoire` (`cpgwalk.evolution.repertoire`): multi-task MAP-Elites over a finished run, its
elites judged at the fine step, written into the run directory so that everything that takes the run
runs the switching controller. Checked: the slopes the build says its controller walks at the fine step
are those `simulate` walks with the run's file; the 0 deg elite is the run's best; the run's config.toml names the file
relative to itself; a build is reproducible; bad requests are refused before anything is written."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from cpgwalk import load_config, simulate
from cpgwalk.cli import main
from cpgwalk.config import read_repertoire
from cpgwalk.evaluation.courses import COURSE_DISTANCE, COURSES
from cpgwalk.evaluation.judge import judge_config
from cpgwalk.evolution.repertoire import WALKED, run_genomes
from cpgwalk.evolution.rundir import load_run_config

DATA = Path(__file__).parent.parent / "data" / "robust-study-seed0-best.json"  # tests/data/README.md
RUN = ["--set", "genome.layout=tilt", "--set", "start.hip_split=0.4", "--dt", "1e-4", "--duration", "2",
       "--population", "8", "--generations", "1", "--quiet", "--no-analysis", "--seed", "3"]


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("rep") / "run"
    assert main(["evolve", *RUN, "--init", str(DATA), "--out", str(out)]) == 0
    return out


def test_the_build_writes_a_controller_every_command_runs(run, tmp_path, capsys):
    built = tmp_path / "built"
    shutil.copytree(run, built)
    assert main(["repertoire", str(built), "--slopes=-1:1", "--iterations", "2", "--batch", "8",
                 "--judge-top", "2", "--threads", "2", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "repertoire.json" in printed and "kept" in printed
    stored = load_run_config(built)
    assert (built / "config.toml").read_text().count('repertoire = "repertoire.json"') == 1
    assert Path(stored.cpg.repertoire) == (built / "repertoire.json").resolve()
    from_file = load_config(path=built / "config.toml")  # the issue's own words: simulate(best, load_config(path=...))
    assert from_file.cpg.repertoire == stored.cpg.repertoire
    rep = read_repertoire(stored)
    best = np.array(json.loads((built / "best.json").read_text())["genes"])
    assert 0.0 in rep.slopes_deg and np.array_equal(rep.genes[list(rep.slopes_deg).index(0.0)], best)
    record = rep.record
    plain = stored.replace(cpg={"repertoire": ""})
    assert record["evaluations"] == len(run_genomes(built, plain)) * 3 + 2 * 8  # every genome on every task, then MT-ME
    # the whole controller, as simulate runs it from the run's own file, walks each task slope the record
    # says it walks, the metres it records, at the fine step with the target's posture as limits
    for slope, walks, metres in zip(record["tasks_deg"], record["walks"], record["fine_distance"], strict=True):
        cfg = judge_config(plain, slope).replace(cpg={"repertoire": stored.cpg.repertoire})
        r = simulate(best, cfg)
        assert r.fitness == pytest.approx(metres, abs=1e-12)
        assert (not r.fell and r.fitness >= WALKED) == walks, slope
    assert any(record["walks"])
    # and the courses whose slope changes along the way, by which it was chosen too
    flat = judge_config(plain, 0.0).replace(cpg={"repertoire": stored.cpg.repertoire})
    for course in COURSES:
        r = simulate(best, flat.replace(terrain=course.terrain(flat.start.hip_x)))
        assert record["courses"][course.name] == (not r.fell and r.fitness >= COURSE_DISTANCE), course.name
    # the switches between the kept elites were checked and written with them
    k = len(rep.slopes_deg)
    assert rep.allowed is not None and rep.allowed.shape == (k, k) and rep.allowed.diagonal().all()
    assert "switch_check" in record and "of the ordered pairs allowed" in printed
    slope2 = {"terrain": {"slope": 2.0}}
    assert simulate(best, from_file.replace(**slope2)).fitness == simulate(best, stored.replace(**slope2)).fitness
    # the run directory's commands run the controller: simulate RUN
    assert main(["simulate", str(built), "--terrain", "slope:1", "--duration", "1"]) == 0
    assert "distance" in capsys.readouterr().out
    # the same run and settings build the same file
    again = tmp_path / "again"
    shutil.copytree(run, again)
    assert main(["repertoire", str(again), "--slopes=-1:1", "--iterations", "2", "--batch", "8",
                 "--judge-top", "2", "--threads", "1", "--quiet"]) == 0
    assert (again / "repertoire.json").read_text() == (built / "repertoire.json").read_text()


@pytest.mark.parametrize("args, words", [
    (["--slopes", "1:3"], "--slopes"),
    (["--slopes", "5:-5"], "LO 5 is above HI -5"),
    (["--slopes", "a:b"], "--slopes"),
    (["--iterations", "-1"], "--iterations"),
    (["--judge-top", "0"], "--judge-top"),
    (["--min-span", "-0.1"], "cpg.slope_min_span"),
])
def test_bad_requests_are_refused_before_anything_is_written(run, tmp_path, capsys, args, words):
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    before = (copy / "config.toml").read_text()
    assert main(["repertoire", str(copy), *args, "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and err.count("\n") == 0
    assert not (copy / "repertoire.json").exists() and (copy / "config.toml").read_text() == before
    assert main(["repertoire", str(tmp_path / "nowhere"), "--quiet"]) == 2
    assert "best.json" in capsys.readouterr().err


# --- a repertoire that cannot brick a run (issue 48) ------------------------------------------------------------

BUILD = ["--slopes", "-1:1", "--iterations", "1", "--batch", "4", "--judge-top", "1", "--no-courses", "--quiet",
         "--no-switch-check"]


def test_a_run_whose_layout_schedules_its_own_gains_is_refused(tmp_path, capsys):
    out = tmp_path / "slope-run"
    assert main(["evolve", "--set", "genome.layout=slope", "--dt", "1e-4", "--duration", "0.5", "--population", "4",
                 "--generations", "1", "--quiet", "--no-analysis", "--out", str(out)]) == 0
    before = (out / "config.toml").read_text()
    assert main(["repertoire", str(out), *BUILD]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "genome.layout = 'slope'" in err
    assert not (out / "repertoire.json").exists() and (out / "config.toml").read_text() == before


def test_a_run_whose_repertoire_file_is_gone_recovers(run, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    text = (copy / "config.toml").read_text().replace('repertoire = ""', 'repertoire = "gone.json"')
    (copy / "config.toml").write_text(text)
    assert main(["simulate", str(copy), "--duration", "0.3"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["simulate", str(copy), "--duration", "0.3", "--set", 'cpg.repertoire=""']) == 0
    assert main(["repertoire", str(copy), *BUILD]) == 0  # built again
    assert main(["simulate", str(copy), "--duration", "0.3"]) == 0
    assert 'repertoire = "repertoire.json"' in (copy / "config.toml").read_text()


def test_the_build_holds_the_runs_lock_and_a_full_disk_leaves_the_run_as_it_was(run, tmp_path, monkeypatch):
    import subprocess
    import sys

    import cpgwalk.evolution.repertoire as repertoire
    from cpgwalk.files import holds_lock
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    refused = []

    def progress(i, n, coverage):  # mid-build: evolve --force from another process is refused
        assert holds_lock(copy)
        res = subprocess.run([sys.executable, "-m", "cpgwalk", "evolve", "--population", "4", "--generations", "1",
                              "--duration", "0.5", "--quiet", "--no-analysis", "--out", str(copy), "--force"],
                             capture_output=True, text=True, timeout=120)
        refused.append((res.returncode, res.stderr))
    before = (copy / "config.toml").read_text()
    real_write = repertoire.atomic_write

    def full_disk(path, write):
        if Path(path).name == "config.toml":
            raise OSError(28, "No space left on device", str(path))
        real_write(path, write)
    monkeypatch.setattr(repertoire, "atomic_write", full_disk)
    with pytest.raises(OSError):
        repertoire.build_repertoire(copy, (-1, 1), 1, 4, judge_top=1, courses=False, check_switches=False,
                                    progress=progress)
    assert refused and refused[0][0] == 2 and "in use" in refused[0][1], refused
    assert not holds_lock(copy)
    assert not (copy / "repertoire.json").exists() and (copy / "config.toml").read_text() == before
    assert not list(copy.glob(".*.tmp"))


def test_a_repertoire_given_on_the_command_line_is_stored_resolved(run, tmp_path, capsys, monkeypatch):
    built = tmp_path / "built"
    shutil.copytree(run, built)
    assert main(["repertoire", str(built), *BUILD]) == 0
    (tmp_path / "rj").mkdir()
    shutil.copy(built / "repertoire.json", tmp_path / "rj" / "ok.json")
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "with"
    assert main(["evolve", *RUN, "--set", "cpg.repertoire=rj/ok.json", "--out", str(out)]) == 0
    monkeypatch.chdir(tmp_path / "rj")  # elsewhere: the stored path still names the file
    assert main(["simulate", str(out), "--duration", "0.3"]) == 0
    assert main(["config", "show", "--config", str(out / "config.toml")]) == 0
    assert str((tmp_path / "rj" / "ok.json").resolve()) in capsys.readouterr().out


@pytest.mark.parametrize("content, words", [
    ("/dev/zero", "not a regular file"),
    ('"0.5"', "list of numbers"),
    ("true", "list of numbers"),
])
def test_a_repertoire_file_of_the_wrong_kind_is_one_line(run, tmp_path, capsys, content, words):
    built = tmp_path / "built"
    shutil.copytree(run, built)
    assert main(["repertoire", str(built), *BUILD]) == 0
    if content == "/dev/zero":
        path = "/dev/zero"
    else:
        doc = json.loads((built / "repertoire.json").read_text())
        doc["genes"][0][0] = json.loads(content)
        path = str(tmp_path / "bad.json")
        Path(path).write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["simulate", str(built), "--duration", "0.3", "--set", f"cpg.repertoire={path}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and words in err and "cpg.repertoire" in err


def test_a_switch_into_an_elite_that_falls_is_not_allowed_and_not_taken(run, tmp_path, capsys):
    """A repertoire of the run's walker at 0 deg and a genome that cannot walk at 3 deg (every gene 0: it
    stands): the check refuses both switches (into it the walker stops; from it, the walker never reaches the
    ramp); with the graph the controller on a 3 deg slope is the walker's own run bit for bit, without it
    the controller stops walking."""
    from cpgwalk.config import Repertoire
    from cpgwalk.evolution.repertoire import write_built
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    cfg = load_run_config(copy)
    best = np.array(json.loads((copy / "best.json").read_text())["genes"])
    faller = np.zeros_like(best)
    write_built(copy, cfg, Repertoire(np.array([0.0, 3.0]), np.stack([best, faller]), np.zeros(2)))
    assert main(["repertoire", str(copy), "--check-switches", "--threads", "2"]) == 0
    assert "0% of the ordered pairs allowed" in capsys.readouterr().out
    stored = load_run_config(copy)
    rep = read_repertoire(stored)
    np.testing.assert_array_equal(rep.allowed, [[True, False], [False, True]])
    held = rep.record["switch_check"]["held_min_s"]
    assert held[0][1] == 0.0 and held[1][0] is None  # it reached the ramp, then stopped; from 1: never
    slope3 = {"terrain": {"slope": 3.0}, "evaluation": {"duration": 2.0}}
    alone = simulate(best, stored.replace(cpg={"repertoire": ""}, **slope3), record_every=100)
    graph = simulate(best, stored.replace(**slope3), record_every=100)
    free = simulate(best, stored.replace(cpg={"switch_graph": False}, **slope3), record_every=100)
    assert not alone.fell and (graph.fitness, graph.fell, graph.t_end) == (alone.fitness, alone.fell, alone.t_end)
    np.testing.assert_array_equal(graph.data["hip_x"], alone.data["hip_x"])
    assert alone.fitness > 0.3 and free.fitness < 0.1 and not np.array_equal(free.data["hip_x"], alone.data["hip_x"])


def test_course_tasks_enter_each_slope_from_a_neighbours(run, tmp_path):
    """`--course-tasks`: a task's ground is its neighbour's slope from placing and its own beyond a kink ahead
    (the packed profile's slope, by finite differences); the build records that its tasks were courses."""
    from cpgwalk.evaluation.pack import ground_profile
    from cpgwalk.evolution.repertoire import COURSE_AHEAD, course_task_config
    cfg = load_run_config(run)
    on = course_task_config(cfg, 2.0, 1.0, 0.4)
    x0 = on.start.hip_x
    d = np.array([0.1, 0.3, 0.5, 0.9])
    h = 1e-4
    slope = np.degrees(np.arctan((ground_profile(on, x0 + d + h) - ground_profile(on, x0 + d - h)) / (2 * h)))
    np.testing.assert_allclose(slope, [1.0, 1.0, 2.0, 2.0], atol=1e-6)
    assert COURSE_AHEAD[0] > 0.0 and on.cpg.repertoire == "" and not on.vary.slope
    built = tmp_path / "courses"
    shutil.copytree(run, built)
    assert main(["repertoire", str(built), *BUILD, "--course-tasks"]) == 0
    assert read_repertoire(load_run_config(built)).record["tasks"].startswith("courses")
