"""`cpgwalk reproduce --quick`: a report with every named quantity, the paper's values, and the
stored network's numbers equal to simulate's."""

import math
import re

from cpgwalk import load_config, networks, simulate
from cpgwalk.cli import main
from cpgwalk.reproduce import PAPER


def test_the_paper_column_is_the_papers_text():
    # typed in by hand from the paper's "Results and Discussion" and Tables 1-2
    expected = {"distance": 1.3744, "speed": 0.13, "step_period": 0.83, "human_speed": 1.09, "slopes": 5.0,
                "first_walker_generation": (5, 6), "plateau_generation": 10, "final_fraction_fallen": 0.20,
                "feedback_off_walkers": 4.73, "connections": 6, "population": 200}
    assert {k: v for k, (v, _) in PAPER.items()} == expected


def test_quick_reproduce_writes_a_complete_report(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--quiet", "--out", str(out)]) == 0
    md = (out / "report.md").read_text()
    page = (out / "index.html").read_text()
    assert page.count("data:image/png;base64,") >= 6 and "http" not in page.replace("http-equiv", "")
    rows = [line.split(" | ") for line in md.splitlines() if line.startswith("| ") and "quantity" not in line
            and "---" not in line and line.count(" | ") == 5]
    table = {(r[0].lstrip("| "), r[1]): r for r in rows}
    named = ["best gait: distance in 10 s (m)", "best gait: speed (m/s)", "best gait: step period (s)",
             "best gait: speed at human size (m/s)", "slopes walked (deg)"]
    for name in named:
        assert (name, "original, stored network") in table, name
    for preset in ("original", "paper"):
        for name in ("first individual without a fall (generation)",
                     "first stable gait: no fall and beyond 0.5 m (generation)",
                     "best fitness plateaus (generation)", "final fraction fallen",
                     "walkers with both feedback paths off, per generation",
                     "evolved best: fitness in 10 s (m; original: rearmost point, paper: hip)",
                     "evolved best: speed at human size (m/s)", "evolved best: slopes of −5…+5° walked"):
            row = table[(name, preset)]
            number = re.match(r"-?\d+(\.\d+)?", row[3])
            # the quick budget was chosen so that with seed 0 every statistic exists (cpgwalk.reproduce.QUICK)
            assert number and math.isfinite(float(number.group(0))), (name, preset, row[3])
    # the paper column holds the paper's values
    assert table[("best gait: distance in 10 s (m)", "original, stored network")][2] == "1.374"
    assert table[("walkers with both feedback paths off, per generation", "paper")][2] == "4.73"
    # the stored network's numbers equal simulate's
    r = simulate(networks.original_best(), load_config(preset="original"), record_every=10)
    assert table[("best gait: distance in 10 s (m)", "original, stored network")][3] == f"{r.fitness:.3f}"
    assert table[("best gait: step period (s)", "original, stored network")][3] == f"{r.step_period:.3f}"
    for section in ("Table 2", "slope test", "hardware stream", "Fig. 5", "Fig. 6"):
        assert section in md and section in page
    # the first Basic Stamp frame, by hand: hips at 2 pi - 3.14 here are the original's 3.14 rad, byte
    # (3.14 - pi/2) / pi * 225 = 112.4 -> 112 = 0x70 (left hip mirrored: 225 - 112.4 -> 112); right knee
    # 112 - 0 = 112; left knee 0
    assert "| 0.00 | 3.143, 3.143, 0.000, 0.000 | `70 70 70 00` |" in md


def test_reproduce_refuses_a_non_empty_folder(tmp_path, capsys):
    (tmp_path / "x").write_text("keep me")
    assert main(["reproduce", "--quick", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "not empty" in err and len(err.strip().splitlines()) == 1
    assert (tmp_path / "x").read_text() == "keep me"
