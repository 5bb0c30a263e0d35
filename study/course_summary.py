"""The course study's tables (rows of `study/course_study.py`): per seed and controller, the slopes (of 11), the
+-3 deg and +-5 deg courses (of 8 each) and the random battery's stepped and smooth courses (of 12 each) walked;
the totals over the seeds; and where the failed random courses end: within 0.5 m after a change of slope or
farther on, on an uphill or a downhill piece, within two touchdowns of a switch or not.

    python study/course_summary.py [ROWS.jsonl ...]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

VARIANTS = ("alone", "switch", "graph", "graph+dwell", "interpolate")
AT_CHANGE = 0.5  # m after a change of slope: the fall is the change's


def rows_of(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def cell(v: dict) -> str:
    return f"{v['slopes']}, {v['courses3']}+{v['courses5']}, {v['random_stepped']}+{v['random_smooth']}"


def where(failed: list[dict]) -> dict[str, int]:
    out = {"at a change": 0, "farther on": 0, "before any change": 0, "uphill": 0, "downhill": 0,
           "within 2 touchdowns of a switch": 0}
    for f in failed:
        if not f["ground"].startswith("random"):
            continue
        past = f.get("past_change_m")
        out["before any change" if past is None else "at a change" if past <= AT_CHANGE else "farther on"] += 1
        out["uphill" if (f.get("slope_here") or 0.0) > 0 else "downhill"] += 1
        out["within 2 touchdowns of a switch"] += int(f.get("since_switch", 10**6) <= 2)
    return out


def main() -> None:
    paths = [Path(p) for p in sys.argv[1:]] or [Path(__file__).parent / "courses" / "rows.jsonl"]
    for path in paths:
        rows = sorted(rows_of(path), key=lambda r: r["seed"])
        print(f"{path}: slopes of 11, +-3 + +-5 deg courses of 8 + 8, random stepped + smooth of 12 + 12")
        print("| seed | elites | switches allowed | " + " | ".join(VARIANTS) + " |")
        for r in rows:
            print(f"| {r['seed']} | {len(r['elites'])} | {r['switch_coverage']:.0%} | "
                  + " | ".join(cell(r["variants"][v]) for v in VARIANTS) + " |")
        totals = {v: {k: sum(r["variants"][v][k] for r in rows) for k in
                      ("slopes", "courses3", "courses5", "random_stepped", "random_smooth")} for v in VARIANTS}
        print(f"| {len(rows)} seeds | | | " + " | ".join(cell(totals[v]) for v in VARIANTS) + " |")
        for v in VARIANTS:
            failed = [f for r in rows for f in r["variants"][v]["failed"]]
            print(v, where(failed))
        if "mujoco_slopes" in rows[0]:
            for v in rows[0]["mujoco_slopes"]:
                print("MuJoCo slopes", v, [sum(bool(x) for x in r["mujoco_slopes"][v]) for r in rows])


if __name__ == "__main__":
    main()
