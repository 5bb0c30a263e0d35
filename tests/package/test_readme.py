"""The README is a front door (issue 49): at most 100 lines, a picture of a gait, and every headline number that
a generated file holds equal to that file's (the reproduce report, the time-step study's summaries)."""

from __future__ import annotations

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def _row(text: str, starts: str) -> list[str]:
    line = next(line for line in text.splitlines() if line.startswith(starts))
    return [cell.strip() for cell in line.strip("|").split("|")]


def test_the_readme_is_short_and_shows_a_gait():
    assert len(README.splitlines()) <= 100
    for image in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README, flags=re.S):
        assert (ROOT / image).is_file(), image
    assert "docs/reproduce/gait-original.png" in README


def test_the_stored_networks_numbers_are_the_reproduce_reports():
    report = (ROOT / "docs" / "reproduce" / "report.md").read_text()
    distance = _row(report, "| best gait: distance in 10 s (m) | original, stored network")[3]
    speed = _row(report, "| best gait: speed (m/s) | original, stored network")[3]
    period = float(_row(report, "| best gait: step period (s) | original, stored network")[3])
    slopes = _row(report, "| slopes walked (deg) | original, stored network")[3]
    row = _row(README, "| `original`, the paper's stored network: distance")
    assert row[1] == f"{distance} m, no fall"
    row = _row(README, "| `original`, stored network: speed, step period")
    assert row[1] == f"{speed} m/s, {period:.2f} s"
    lo, hi = (int(x) for x in slopes.split(" … "))
    assert f"{lo:+d}°".replace("-", "−") in _row(README, "| `original`, stored network: slopes walked")[1]
    assert f"+{hi}°" in _row(README, "| `original`, stored network: slopes walked")[1]


def test_the_time_steps_numbers_are_the_studys():
    kept = {}
    for rule in ("first-step", "crossing"):
        summary = json.loads((ROOT / "study" / "dt" / f"{rule}-summary.json").read_text())
        steps = {t["dt"]: t["kept"] for t in summary["paper"]["steps"]}
        kept[rule] = [round(100 * steps[dt]) for dt in (1e-4, 5e-4)]
    cell = _row(README, "| time step with the touchdown at the crossing")[1]
    assert cell == f"{kept['crossing'][0]} / {kept['crossing'][1]} % (first step below ground: " \
                   f"{kept['first-step'][0]} / {kept['first-step'][1]} %)"


def test_the_configuration_page_states_the_number_of_keys():
    import dataclasses
    import re

    from cpgwalk.config.sections import SECTIONS
    text = (ROOT / "docs" / "configuration.md").read_text()
    stated = int(re.search(r"(\d+) keys in all", text).group(1))
    assert stated == sum(len(dataclasses.fields(section)) for section in SECTIONS.values())


def test_the_reflex_probes_numbers_are_its_rows():
    """The README's reflex row against the probe's rows and round four's preset rows (study/): the 0.05 N s push
    survived at every phase (the bisection's value at least 0.05), and the planted stepping walkers (>= 1 m, >= 10
    steps, median stance slip < 1 cm, hip >= 0.12 m, |theta1| <= 0.6 rad)."""
    def rows(path: str) -> list[dict]:
        return [json.loads(line) for line in (ROOT / path).read_text().splitlines()]

    def counts(rs: list[dict]) -> tuple[int, int, int]:
        planted = sum(not r["fell"] and r["distance"] >= 1.0 and r["steps"] >= 10 and r["slip_median"] is not None
                      and r["slip_median"] < 0.01 and r["hip_height_min"] >= 0.12
                      and max(abs(r["theta1_min"]), abs(r["theta1_max"])) <= 0.6 for r in rs)
        return (sum((r["push_forward"] or 0) >= 0.05 for r in rs), sum((r["push_backward"] or 0) >= 0.05 for r in rs),
                planted)
    probe = counts(rows("study/reflex/probe.jsonl"))
    before = counts(rows("study/robust/crossing+qd5x+vary8x2+gated-target-validate-run@1e-4.jsonl"))
    cell = _row(README, "| `robust`'s walkers with reflexes on the servo targets")[1]
    assert cell == (f"{probe[0]} / {probe[1]} of 10 (without: {before[0]} / {before[1]}); {probe[2]} of 10 "
                    f"({before[2]})")


def test_the_course_studys_numbers_are_its_rows():
    """The README's courses row against the course study's rows (study/courses/rows.jsonl): the +-5 deg courses
    of the sixteen and the random battery walked, summed over the seeds, by the best alone and by the
    repertoire switching through its checked switches."""
    rows = [json.loads(line) for line in (ROOT / "study" / "courses" / "rows.jsonl").read_text().splitlines()]

    def total(variant: str, *keys: str) -> int:
        return sum(r["variants"][variant][k] for r in rows for k in keys)
    cell = _row(README, "| `robust` with its repertoire of gaits")[1]
    assert cell == (f"{total('alone', 'courses5')} / {total('graph', 'courses5')} of {8 * len(rows)}; "
                    f"{total('alone', 'random_stepped', 'random_smooth')} / "
                    f"{total('graph', 'random_stepped', 'random_smooth')} of {24 * len(rows)}")
