"""The robust-walking target part by part for stored study rows, side by side (docs/howto/robust.md).

    python study/robust_parts.py A.jsonl B.jsonl ...

Per file (one candidate's rows, `robust_study.py`): seeds; stepping upright walkers on flat ground; all 11 slopes;
median slopes walked; a stable cycle yes / no / undecided; the target's 0.05 N s backward / forward push at every
phase; median forward and backward push; >= 1 m in 10 s in MuJoCo; the whole target. Where a file has round four's
stability answer beside it (ROWS.stability.json, `study/stability.py`), `stable` is that answer.
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from robust_study import TARGET, meets_target, push_meets_target, upright_walker  # noqa: E402


def parts(rows: list[dict]) -> dict[str, str]:
    def median(key: str) -> str:
        values = [r[key] for r in rows if r.get(key) is not None]
        return f"{statistics.median(values):.3f}" if values else "—"
    stable = [r.get("stable") for r in rows]
    mujoco = [r for r in rows if r.get("mujoco_10s") and (r.get("mujoco_distance") or 0.0) >= TARGET["distance"]]
    return {
        "seeds": str(len(rows)),
        "stepping upright walkers": str(sum(upright_walker(r) for r in rows)),
        "all 11 slopes": str(sum(r["slopes_walked"] == 11 for r in rows)),
        "median slopes walked": f"{statistics.median(r['slopes_walked'] for r in rows):g}",
        "stable yes / no / undecided": f"{stable.count(True)} / {stable.count(False)} / {stable.count(None)}",
        "0.05 N s backward / forward at every phase": (f"{sum(push_meets_target(r, 'push_backward') for r in rows)} / "
                                                        f"{sum(push_meets_target(r, 'push_forward') for r in rows)}"),
        "median push forward / backward (N s)": f"{median('push_forward')} / {median('push_backward')}",
        ">= 1 m in 10 s in MuJoCo": str(len(mujoco)),
        "whole target": str(sum(meets_target(r) for r in rows)),
    }


def with_stability(path: Path, rows: list[dict]) -> list[dict]:
    """The rows with `stable` and `target` as round four's answer says (`study/stability.py`'s ROWS.stability.json
    beside the file, where there is one: yes or no for every stepping walker)."""
    sidecar = path.with_suffix(".stability.json")
    if not sidecar.exists():
        return rows
    answers = json.loads(sidecar.read_text())
    out = []
    for r in rows:
        answer = answers.get(str(r["seed"]))
        r = {**r, "stable": answer["stable"]} if answer else r
        out.append({**r, "target": meets_target(r)})
    return out


def main() -> None:
    tables = {Path(p).stem: parts(with_stability(Path(p), [json.loads(line) for line in open(p)]))
              for p in sys.argv[1:]}
    names = list(tables)
    print("| part | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for key in next(iter(tables.values())):
        print(f"| {key} | " + " | ".join(tables[n][key] for n in names) + " |")


if __name__ == "__main__":
    main()
