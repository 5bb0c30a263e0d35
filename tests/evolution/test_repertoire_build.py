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
from cpgwalk.evolution.repertoire import WALKED, judge_config, run_genomes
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
