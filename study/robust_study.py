"""The robust-walking study: evolve each candidate on several seeds, analyse every best genome.

    python study/robust_study.py CANDIDATE [CANDIDATE ...] [--seeds 0-9] [--threads 1]
        [--out study]

A candidate is a name from CANDIDATES below: the overrides evolution runs with, and the
overrides the best genome is then analysed under (the `paper` body and physics with the
candidate's body options, the objective off). For each seed the script writes one JSON line to
OUT/CANDIDATE.jsonl (resumable: seeds already there are skipped) and at the end prints the
study's table row per candidate: seeds whose best walks all 11 slopes of -5..+5 deg, seeds that
meet the whole target of the robust-walking issue, median stance slip, lowest hip, theta1
range, stable, smallest push survived, courses whose slope changes along the way walked, MuJoCo,
wall time per run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from cpgwalk import analyze, load_config
from cpgwalk.evolution.run import evolve
from cpgwalk.spec import target

# name: (evolution overrides, analysis overrides); both on top of the `paper` preset
POSTURE = {"objective.min_hip_height": 0.12, "objective.max_tilt": 0.6}
TILT = {"genome.layout": "tilt"}
SPLIT = {"start.hip_split": 0.4}
MEAN5 = {"objective.slopes": [-4.0, -2.0, 0.0, 2.0, 4.0], "objective.aggregate": "mean"}
WIDE5 = {"objective.slopes": [-5.0, -2.5, 0.0, 2.5, 5.0], "objective.aggregate": "mean"}
CANDIDATES: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "paper": ({}, {}),
    "mu2": ({"ground.mu": 2.0}, {}),
    "mu-inf+posture": ({"ground.mu": float("inf"), **POSTURE}, {}),
    "mu2+posture": ({"ground.mu": 2.0, **POSTURE}, {}),
    "posture": (dict(POSTURE), {}),
    "posture+slip2": ({**POSTURE, "objective.slip_weight": 2.0}, {}),
    "inertia": ({"body.link1_inertia": 1e-3}, {"body.link1_inertia": 1e-3}),
    "inertia+posture": ({"body.link1_inertia": 1e-3, **POSTURE}, {"body.link1_inertia": 1e-3}),
    "inertia+posture+slip2": ({"body.link1_inertia": 1e-3, **POSTURE, "objective.slip_weight": 2.0},
                              {"body.link1_inertia": 1e-3}),
    "inertia3+posture": ({"body.link1_inertia": 3e-3, **POSTURE}, {"body.link1_inertia": 3e-3}),
    "inertia+posture+mean3": ({"body.link1_inertia": 1e-3, **POSTURE, "objective.slopes": [-4.0, 0.0, 4.0],
                               "objective.aggregate": "mean"}, {"body.link1_inertia": 1e-3}),
    "inertia+posture+min3": ({"body.link1_inertia": 1e-3, **POSTURE, "objective.slopes": [-3.0, 0.0, 3.0],
                              "objective.aggregate": "min"}, {"body.link1_inertia": 1e-3}),
    "survival": ({"objective.survival": True}, {}),
    "survival+posture": ({"objective.survival": True, **POSTURE}, {}),
    "survival+inertia+posture": ({"objective.survival": True, "body.link1_inertia": 1e-3, **POSTURE},
                                 {"body.link1_inertia": 1e-3}),
    "tilt+inertia+posture": ({**TILT, "body.link1_inertia": 1e-3, **POSTURE}, {**TILT, "body.link1_inertia": 1e-3}),
    "tilt+survival+inertia+posture": ({**TILT, "objective.survival": True, "body.link1_inertia": 1e-3, **POSTURE},
                                      {**TILT, "body.link1_inertia": 1e-3}),
    "tilt+survival+posture": ({**TILT, "objective.survival": True, **POSTURE}, dict(TILT)),
    "survival+posture+mean5": ({"objective.survival": True, **POSTURE, "objective.slopes": [-4.0, -2.0, 0.0, 2.0, 4.0],
                                "objective.aggregate": "mean"}, {}),
    "survival+posture+min3": ({"objective.survival": True, **POSTURE, "objective.slopes": [-4.0, 0.0, 4.0],
                               "objective.aggregate": "min"}, {}),
    "survival+inertia+posture+mean5": ({"objective.survival": True, "body.link1_inertia": 1e-3, **POSTURE,
                                        "objective.slopes": [-4.0, -2.0, 0.0, 2.0, 4.0], "objective.aggregate": "mean"},
                                       {"body.link1_inertia": 1e-3}),
    "tilt+survival+posture+mean5": ({**TILT, "objective.survival": True, **POSTURE,
                                     "objective.slopes": [-4.0, -2.0, 0.0, 2.0, 4.0], "objective.aggregate": "mean"},
                                    dict(TILT)),
    "split": (dict(SPLIT), dict(SPLIT)),
    "split+survival+posture": ({**SPLIT, "objective.survival": True, **POSTURE}, dict(SPLIT)),
    "split+survival+posture+mean5": ({**SPLIT, "objective.survival": True, **POSTURE, **MEAN5}, dict(SPLIT)),
    "split+survival+mean5": ({**SPLIT, "objective.survival": True, **MEAN5}, dict(SPLIT)),
    "split+survival+posture+min5": ({**SPLIT, "objective.survival": True, **POSTURE, **MEAN5,
                                     "objective.aggregate": "min"}, dict(SPLIT)),
    "split+survival+posture+wide5": ({**SPLIT, "objective.survival": True, **POSTURE, **WIDE5}, dict(SPLIT)),
    "split+inertia+survival+posture+mean5": ({**SPLIT, "body.link1_inertia": 1e-3, "objective.survival": True,
                                              **POSTURE, **MEAN5}, {**SPLIT, "body.link1_inertia": 1e-3}),
    "split+tilt+survival+posture+mean5": ({**SPLIT, **TILT, "objective.survival": True, **POSTURE, **MEAN5},
                                          {**SPLIT, **TILT}),
    "split+survival+posture+mean5+slip2": ({**SPLIT, "objective.survival": True, **POSTURE, **MEAN5,
                                            "objective.slip_weight": 2.0}, dict(SPLIT)),
    "split+survival+posture+mean5+x60": ({**SPLIT, "objective.survival": True, **POSTURE, **MEAN5,
                                          "ga.generations": 60}, dict(SPLIT)),
    "split+survival+posture+mean5+cmaes": ({**SPLIT, "objective.survival": True, **POSTURE, **MEAN5,
                                           "ga.optimizer": "cmaes"}, dict(SPLIT)),
}

# round two (docs/howto/robust.md): MAP-Elites on flat ground finds planted walkers, a GA started from them
# evolves under conditions that vary and widen ([vary], [incremental]); the robust body, posture and survival
ROBUST_BODY = {**TILT, **SPLIT}
STAGED = {**ROBUST_BODY, "objective.survival": True, **POSTURE, "ga.optimizer": "map-elites",
          "incremental.generations": 30}
START_VARIED = {"vary.hold": [0.1, 0.4], "vary.hip_height": [0.2, 0.215]}
# the choice of best.json ([select]; the study's rounds named these vary.validate, vary.battery, vary.validate_from and
# vary.battery_gate): the bounds battery; the target's among the whole run; and with the gait gate
BOUNDS = {"select.battery": "bounds"}
TARGET_RUN = {"select.battery": "target", "select.candidates": "run"}
GATED_RUN = {**TARGET_RUN, "select.gate": True}
SLOPE_WIDENING = {"vary.slope": [-5.0, 5.0], "vary.widen_generations": 20, "vary.widen_from": 0.1}
CANDIDATES.update({
    "qd+vary4": ({**STAGED, "vary.conditions": 4, **START_VARIED, **SLOPE_WIDENING}, dict(ROBUST_BODY)),
    "qd+vary4+q25": ({**STAGED, "vary.conditions": 4, **START_VARIED, **SLOPE_WIDENING, "vary.aggregate": "quantile",
                      "vary.quantile": 0.25}, dict(ROBUST_BODY)),
    "qd+vary6+mu+push": ({**STAGED, "vary.conditions": 6, **START_VARIED, **SLOPE_WIDENING, "vary.mu": [0.8, 1.2],
                          "vary.push_impulse": [-0.03, 0.03], "vary.push_time": [1.0, 4.0]}, dict(ROBUST_BODY)),
    "vary4": ({**ROBUST_BODY, "objective.survival": True, **POSTURE, "vary.conditions": 4, **START_VARIED,
               **SLOPE_WIDENING}, dict(ROBUST_BODY)),
})
BALANCE = {"genome.layout": "balance"}
BALANCE_BODY = {**SPLIT, **BALANCE}
# body co-evolution (docs/howto/morphology.md): the same objectives with genome.body
BODY = {"genome.body": True}
CANDIDATES.update({
    "paper+body": (dict(BODY), dict(BODY)),
    "survival+posture+body": ({"objective.survival": True, **POSTURE, **BODY}, dict(BODY)),
})
CANDIDATES.update({
    "qd+vary4+balance": ({**STAGED, **BALANCE, "vary.conditions": 4, **START_VARIED, **SLOPE_WIDENING},
                         dict(BALANCE_BODY)),
    "qd+vary4+balance+score2": ({**STAGED, **BALANCE, "vary.conditions": 4, **START_VARIED, **SLOPE_WIDENING,
                                 "evaluation.score_after": 2.0}, dict(BALANCE_BODY)),
    "qd+vary4+score2": ({**STAGED, "vary.conditions": 4, **START_VARIED, **SLOPE_WIDENING,
                         "evaluation.score_after": 2.0}, dict(ROBUST_BODY)),
    "qd+vary4+validate": ({**STAGED, "vary.conditions": 4, **START_VARIED, **SLOPE_WIDENING, **BOUNDS},
                          dict(ROBUST_BODY)),
    "qd+vary4+balance+validate": ({**STAGED, **BALANCE, "vary.conditions": 4, **START_VARIED, **SLOPE_WIDENING,
                                   "select.battery": "bounds"}, dict(BALANCE_BODY)),
})

# the time-step issue (docs/model.md, The time step): search at a coarser step, judge at 1e-5 s (the fine
# record, the validation battery), the saved work given to the search: stage 1 five times round two's
# budget (200 x 150), stage 2 as round two's or twice as long (60 generations, the slope widening over 40)
STAGE2_X2 = {"incremental.generations": 60, "vary.widen_generations": 40}
CANDIDATES.update({
    "qd5x+vary4+validate@2e-5": ({**STAGED, "vary.conditions": 4, **START_VARIED, **SLOPE_WIDENING,
                                  "select.battery": "bounds", "ga.generations": 150, "evaluation.dt": 2e-5},
                                 dict(ROBUST_BODY)),
    "qd5x+vary4x2+validate@5e-5": ({**STAGED, "vary.conditions": 4, **START_VARIED, **SLOPE_WIDENING,
                                    "select.battery": "bounds", "ga.generations": 150, **STAGE2_X2,
                                    "evaluation.dt": 5e-5}, dict(ROBUST_BODY)),
    "qd5x+vary4x2+validate@1e-4": ({**STAGED, "vary.conditions": 4, **START_VARIED, **SLOPE_WIDENING,
                                    "select.battery": "bounds", "ga.generations": 150, **STAGE2_X2,
                                    "evaluation.dt": 1e-4}, dict(ROBUST_BODY)),
    # and the step itself varied in stage 2 (vary.dt), between the fine step's double and 1e-4 s
    "qd5x+vary4x2+vdt+validate@1e-4": ({**STAGED, "vary.conditions": 4, **START_VARIED, **SLOPE_WIDENING,
                                        "select.battery": "bounds", "ga.generations": 150, **STAGE2_X2,
                                        "evaluation.dt": 1e-4, "vary.dt": [2e-5, 1e-4]}, dict(ROBUST_BODY)),
    # the wall time the coarse step left unspent (the 1e-4 s pipeline takes a third of round two's) given to
    # stage 2: eight condition sets a generation instead of four
    "qd5x+vary8x2+validate@1e-4": ({**STAGED, "vary.conditions": 8, **START_VARIED, **SLOPE_WIDENING,
                                    "select.battery": "bounds", "ga.generations": 150, **STAGE2_X2,
                                    "evaluation.dt": 1e-4}, dict(ROBUST_BODY)),
    # selection by the whole target: best.json the genome of the last population that walks the most of the
    # target's battery at the fine step (every slope, pushes of 0.05 N s either way at four phases, the start)
    "qd5x+vary8x2+target-validate@1e-4": ({**STAGED, "vary.conditions": 8, **START_VARIED, **SLOPE_WIDENING,
                                           "select.battery": "target", "ga.generations": 150,
                                           **STAGE2_X2, "evaluation.dt": 1e-4}, dict(ROBUST_BODY)),
    # ... and the choice made among every genome of the run, stage 1's MAP-Elites archive too
    # (vary.validate_from = run): the repertoire study found genomes walking more slopes there
    "qd5x+vary8x2+target-validate-run@1e-4": ({**STAGED, "vary.conditions": 8, **START_VARIED, **SLOPE_WIDENING,
                                               "select.battery": "target",
                                               "select.candidates": "run", "ga.generations": 150,
                                               **STAGE2_X2, "evaluation.dt": 1e-4}, dict(ROBUST_BODY)),
    # ... with the target's gait parts as a gate before the count (vary.battery_gate): the choice among the whole
    # run found creepers and sliders that walk many slopes
    "qd5x+vary8x2+gated-target-validate-run@1e-4": ({**STAGED, "vary.conditions": 8, **START_VARIED,
                                                     **SLOPE_WIDENING, "select.battery": "target",
                                                     "select.candidates": "run", "select.gate": True,
                                                     "ga.generations": 150, **STAGE2_X2, "evaluation.dt": 1e-4},
                                                    dict(ROBUST_BODY)),
    # round four: the preset's pipeline with the touchdown at the crossing (eq. 4.1b), the preset now
    "crossing+qd5x+vary8x2+gated-target-validate-run@1e-4": ({**STAGED, "vary.conditions": 8, **START_VARIED,
                                                              **SLOPE_WIDENING, **TARGET_RUN,
                                                              "select.gate": True, "ga.generations": 150,
                                                              **STAGE2_X2, "evaluation.dt": 1e-4},
                                                             dict(ROBUST_BODY)),
    # ... with 16 condition sets drawn afresh in the battery (vary.battery_draws; lever 2: every varied quantity at
    # once, from a stream no generation draws from)
    "qd5x+vary8x2+gated-target-fresh16-validate-run@1e-4": ({**STAGED, "vary.conditions": 8, **START_VARIED,
                                                             **SLOPE_WIDENING, **TARGET_RUN,
                                                             "select.gate": True, "vary.battery_draws": 16,
                                                             "ga.generations": 150, **STAGE2_X2,
                                                             "evaluation.dt": 1e-4}, dict(ROBUST_BODY)),
    # ... at twenty times round two's stage-1 budget (200 x 600 MAP-Elites; lever 1's 20x)
    "qd20x+vary8x2+gated-target-validate-run@1e-4": ({**STAGED, "vary.conditions": 8, **START_VARIED,
                                                      **SLOPE_WIDENING, "select.battery": "target",
                                                      "select.candidates": "run", "select.gate": True,
                                                      "ga.generations": 600, **STAGE2_X2, "evaluation.dt": 1e-4},
                                                     dict(ROBUST_BODY)),
    # ... and stage 2 twice as long again (120 generations, the slope widening over 80)
    "qd5x+vary8x4+gated-target-validate-run@1e-4": ({**STAGED, "vary.conditions": 8, **START_VARIED,
                                                     **SLOPE_WIDENING, "select.battery": "target",
                                                     "select.candidates": "run", "select.gate": True,
                                                     "ga.generations": 150, "incremental.generations": 120,
                                                     "vary.widen_generations": 80, "evaluation.dt": 1e-4},
                                                    dict(ROBUST_BODY)),
    # round three's lever 3: the gated candidate with the slope layout (the balance paths, the gradient sensed at
    # each touchdown, nine parameters scheduled on it and a slope term into the hips, docs/model.md §5)
    "slope+qd5x+vary8x2+gated-target-validate-run@1e-4": ({**STAGED, "genome.layout": "slope", "vary.conditions": 8,
                                                           **START_VARIED, **SLOPE_WIDENING, **TARGET_RUN,
                                                           "select.gate": True, "ga.generations": 150,
                                                           **STAGE2_X2, "evaluation.dt": 1e-4},
                                                          {**ROBUST_BODY, "genome.layout": "slope"}),
    # ... and stage 2 started from stage 1's gaits with their slope genes neutral (incremental.neutral_slope)
    "slope-neutral+qd5x+vary8x2+gated-target-validate-run@1e-4": (
        {**STAGED, "genome.layout": "slope", "incremental.neutral_slope": True, "vary.conditions": 8,
         **START_VARIED, **SLOPE_WIDENING, "select.battery": "target",
         "select.candidates": "run", "select.gate": True, "ga.generations": 150, **STAGE2_X2,
         "evaluation.dt": 1e-4}, {**ROBUST_BODY, "genome.layout": "slope"}),
    # the target's push in stage 2's conditions: an impulse of up to 0.05 N s either way at a time drawn in
    # [1, 4] s, i.e. at any phase of the step (and at both bounds in the validation battery)
    "qd5x+vary8x2+push+validate@1e-4": ({**STAGED, "vary.conditions": 8, **START_VARIED, **SLOPE_WIDENING,
                                         "select.battery": "bounds", "ga.generations": 150, **STAGE2_X2,
                                         "evaluation.dt": 1e-4, "vary.push_impulse": [-0.05, 0.05],
                                         "vary.push_time": [1.0, 4.0]}, dict(ROBUST_BODY)),
    # the preset's pipeline (the gated choice among the whole run) with the target's push among stage 2's
    # conditions: the push survivors found few genomes walking a forward 0.05 N s push, so the search pays for it
    "qd5x+vary8x2+push+gated-target-validate-run@1e-4": ({**STAGED, "vary.conditions": 8, **START_VARIED,
                                                          **SLOPE_WIDENING, **TARGET_RUN,
                                                          "select.gate": True, "ga.generations": 150,
                                                          **STAGE2_X2, "evaluation.dt": 1e-4,
                                                          "vary.push_impulse": [-0.05, 0.05],
                                                          "vary.push_time": [1.0, 4.0]}, dict(ROBUST_BODY)),
    # ... and the forward push in the objective of both stages instead (objective.push_impulse: 0.05 N s at 2 s in
    # every evaluation): the preset's choice is a stage-1 archive genome on most seeds, which stage 2's conditions
    # cannot change
    "qd5x+push-objective+vary8x2+gated-target-validate-run@1e-4": ({**STAGED, "vary.conditions": 8, **START_VARIED,
                                                                    **SLOPE_WIDENING, "select.battery": "target",
                                                                    "select.candidates": "run",
                                                                    "select.gate": True, "ga.generations": 150,
                                                                    **STAGE2_X2, "evaluation.dt": 1e-4,
                                                                    "objective.push_impulse": 0.05,
                                                                    "objective.push_time": 2.0}, dict(ROBUST_BODY)),
    # ... and both push directions at two phases half a step apart in stage 1's objective (objective.pushes: every
    # MAP-Elites evaluation four pushed walks, scored by the worst), the target's push drawn in stage 2's conditions
    "qd5x+pushes4+vary8x2+push+gated-target-validate-run@1e-4": (
        {**STAGED, "vary.conditions": 8, **START_VARIED, **SLOPE_WIDENING, **GATED_RUN, "ga.generations": 150,
         **STAGE2_X2, "evaluation.dt": 1e-4, "objective.pushes": [[0.05, 2.0], [-0.05, 2.0], [0.05, 2.1], [-0.05, 2.1]],
         "incremental.objective_pushes": False, "vary.push_impulse": [-0.05, 0.05], "vary.push_time": [1.0, 4.0]},
        dict(ROBUST_BODY)),
    # ... with the four pushed walks combined lexicographically (pushes survived first, then the mean distance):
    # a fall after a push no longer keeps part of the fitness
    "qd5x+pushes4-lex+vary8x2+push+gated-target-validate-run@1e-4": (
        {**STAGED, "vary.conditions": 8, **START_VARIED, **SLOPE_WIDENING, **GATED_RUN, "ga.generations": 150,
         **STAGE2_X2, "evaluation.dt": 1e-4, "objective.pushes": [[0.05, 2.0], [-0.05, 2.0], [0.05, 2.1], [-0.05, 2.1]],
         "objective.aggregate": "lexicographic", "incremental.objective_pushes": False,
         "vary.push_impulse": [-0.05, 0.05], "vary.push_time": [1.0, 4.0]}, dict(ROBUST_BODY)),
    # ... with a push train instead (objective.push_count): two pushed walks in stage 1's objective, each six
    # pushes of 0.05 N s 1.37 s apart alternating in sign (one walk starting forward, one backward), so that the
    # pushes land at six phases of the step and the search cannot time them; scored by the worse walk
    "qd5x+train6x2+vary8x2+push+gated-target-validate-run@1e-4": (
        {**STAGED, "vary.conditions": 8, **START_VARIED, **SLOPE_WIDENING, **GATED_RUN, "ga.generations": 150,
         **STAGE2_X2, "evaluation.dt": 1e-4, "objective.pushes": [[0.05, 2.0], [-0.05, 2.0]],
         "objective.push_count": 6, "objective.push_interval": 1.37, "incremental.objective_pushes": False,
         "vary.push_impulse": [-0.05, 0.05], "vary.push_time": [1.0, 4.0]}, dict(ROBUST_BODY)),
    # the gyro layout (the balance paths and the rate of Link 1's tilt into the hips, docs/model.md eq. 5.14) in
    # the pipeline with the target's push drawn in stage 2's conditions: a derivative answer to a push's pitch
    "gyro+qd5x+vary8x2+push+gated-target-validate-run@1e-4": (
        {**STAGED, "genome.layout": "gyro", "vary.conditions": 8, **START_VARIED, **SLOPE_WIDENING,
         **GATED_RUN,
         "ga.generations": 150, **STAGE2_X2, "evaluation.dt": 1e-4, "vary.push_impulse": [-0.05, 0.05],
         "vary.push_time": [1.0, 4.0]}, {**ROBUST_BODY, "genome.layout": "gyro"}),
})

MIN_STEPS = target.STEPPING_TOUCHDOWNS  # swing touchdowns in 10 s on flat ground: fewer shuffles or slides

# the target for one seed (cpgwalk.spec.target, where it is written once)
TARGET = {"distance": target.DISTANCE, "slip": target.SLIP, "hip": target.UPRIGHT_HIP, "tilt": target.UPRIGHT_TILT,
          "push": target.PUSH}


# the push test's bisection (`pushes.largest_push`) resolves 1/256 N s: a largest push within that below the
# target's leaves the target's own push undecided, which `check_target_pushes` then tries itself
PUSH_RESOLUTION = 1.0 / 256


def push_meets_target(row: dict[str, Any], key: str) -> bool:
    """The target's push survived at every phase: by the bisection's value, or where that left it undecided,
    by the push itself (`<key>_at_target`)."""
    return (row[key] or 0) >= TARGET["push"] or row.get(f"{key}_at_target") is True


def check_target_pushes(row: dict[str, Any], cfg) -> None:
    """For each direction whose largest push lies within the bisection's resolution below the target's: the
    target's push itself at every phase of the test (`pushes.largest_push` with it as the largest impulse
    tried and no bisection), into `<key>_at_target`."""
    from cpgwalk.analysis import pushes as pu
    from cpgwalk.evaluation.judge import fine_config
    assert pu.PUSH_MAX / 2 ** pu.PUSH_ITERATIONS == PUSH_RESOLUTION
    for key, direction in (("push_forward", 1.0), ("push_backward", -1.0)):
        value = row.get(key)
        if value is not None and TARGET["push"] - PUSH_RESOLUTION <= value < TARGET["push"]:
            largest = pu.largest_push(np.array(row["genes"]), fine_config(cfg), direction, push_max=TARGET["push"],
                                      iterations=0)
            row[f"{key}_at_target"] = largest == TARGET["push"]


def meets_target(row: dict[str, Any]) -> bool:
    return (not row["fell"] and row["distance"] >= TARGET["distance"] and row["slopes_walked"] == 11
            and row["slip_median"] is not None and row["slip_median"] < TARGET["slip"]
            and row["hip_height_min"] >= TARGET["hip"]
            and max(abs(row["theta1_min"]), abs(row["theta1_max"])) <= TARGET["tilt"]
            and row["stable"] is True and push_meets_target(row, "push_forward")
            and push_meets_target(row, "push_backward")
            and row.get("mujoco_10s", True) is not False
            and (row.get("mujoco_distance") is None or row["mujoco_distance"] >= TARGET["distance"]))


def upright_walker(row: dict[str, Any]) -> bool:
    """The target on flat ground alone: >= 1 m without a fall, stepping (>= MIN_STEPS swing touchdowns:
    not a shuffle), planted, high and upright."""
    return (not row["fell"] and row["distance"] >= TARGET["distance"] and row["steps"] >= MIN_STEPS
            and row["slip_median"] is not None
            and row["slip_median"] < TARGET["slip"] and row["hip_height_min"] >= TARGET["hip"]
            and max(abs(row["theta1_min"]), abs(row["theta1_max"])) <= TARGET["tilt"])


RUN_FIELDS = ("candidate", "seed", "wall_s", "best_fitness", "stages", "validated", "genes", "judged_as")


def judged_rows(out: Path) -> dict[tuple[str, tuple[float, ...]], dict[str, Any]]:
    """Every stored row of --out by (its candidate's analysis settings, its genes): a best genome that another
    candidate's run found too is judged once (the judging is deterministic), its measures reused."""
    index = {}
    for cand in CANDIDATES:
        analyse_over = candidate(cand)[1]
        path = out / f"{cand}.jsonl"
        if path.exists():
            for line in path.read_text().splitlines():
                row = json.loads(line)
                index.setdefault((json.dumps(analyse_over, sort_keys=True), tuple(row["genes"])), row)
    return index


# the candidates of rounds one to three ran with the touchdown's anchor at the first step below the ground (eq. 4.1a),
# round four (issue: reflexes on the servo targets): the preset's pipeline with the reflex layout (eqs. 5.15-5.17),
# and with pushes at random times and sizes among the varied conditions, scored by the lower quartile
REFLEX = {"genome.layout": "reflex"}
ROUND3_PIPELINE = {**STAGED, "vary.conditions": 8, **START_VARIED, **SLOPE_WIDENING, **GATED_RUN,
                   "ga.generations": 150, **STAGE2_X2, "evaluation.dt": 1e-4}
RANDOM_PUSHES = {"vary.push_impulse": [-0.06, 0.06], "vary.push_time": [0.5, 4.0], "vary.aggregate": "quantile",
                 "vary.quantile": 0.25}
CANDIDATES.update({
    "crossing+reflex+qd5x+vary8x2+gated-target-validate-run@1e-4": ({**ROUND3_PIPELINE, **REFLEX},
                                                                    {**SPLIT, **REFLEX}),
    "crossing+reflex+pushes-q25+qd5x+vary8x2+gated-target-validate-run@1e-4": (
        {**ROUND3_PIPELINE, **REFLEX, **RANDOM_PUSHES}, {**SPLIT, **REFLEX}),
    "crossing+tilt+pushes-q25+qd5x+vary8x2+gated-target-validate-run@1e-4": (
        {**ROUND3_PIPELINE, **RANDOM_PUSHES}, dict(ROBUST_BODY)),
})

# the `paper` preset's rule until round four made it the crossing (4.1b): pinned, so that they rerun as measured;
# a candidate named crossing+... runs with the preset's crossing
FIRST_STEP = {"ground.touchdown": "first-step"}


def candidate(name: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The candidate's (evolution, analysis) overrides, with the touchdown rule it was measured under."""
    evolve_over, analyse_over = CANDIDATES[name]
    if name.startswith("crossing+"):
        return evolve_over, analyse_over
    return {**FIRST_STEP, **evolve_over}, {**FIRST_STEP, **analyse_over}


def run_seed(name: str, seed: int, threads: int, generations: int, population: int,
             judged: dict[tuple[str, tuple[float, ...]], dict[str, Any]] | None = None) -> dict[str, Any]:
    evolve_over, analyse_over = candidate(name)
    cfg = load_config(overrides={"ga.generations": generations, "ga.population": population, **evolve_over})
    started = time.perf_counter()
    stages = None
    with tempfile.TemporaryDirectory() as tmp:
        result = evolve(cfg, seed=seed, out_dir=Path(tmp) / "run", threads=threads)
        if (Path(tmp) / "run" / "seeds.json").exists():  # a run of two stages: what stage 1 handed on
            record = json.loads((Path(tmp) / "run" / "seeds.json").read_text())
            stages = {"stage1_walkers": record["walkers"], "stage1_candidates": record["candidates"],
                      "stage2_seeds": len(record["chosen"]), "how": record["how"]}
        validated = json.loads((Path(tmp) / "run" / "best.json").read_text()).get("validated")
    wall = time.perf_counter() - started
    genes = [float(g) for g in result.best_genes]
    row = {"candidate": name, "seed": seed, "wall_s": round(wall, 1), "best_fitness": result.best_fitness}
    before = (judged or {}).get((json.dumps(analyse_over, sort_keys=True), tuple(genes)))
    if before is not None:  # the same genome, judged under the same settings: its measures
        row.update({k: v for k, v in before.items() if k not in RUN_FIELDS})
        row["judged_as"] = before.get("judged_as") or f"{before['candidate']} seed {before['seed']}"
    else:
        row.update(judge(result.best_genes, load_config(overrides=analyse_over)))
    row["genes"], row["stages"] = genes, stages
    if validated is not None:  # the validation's choice, without its list of conditions
        row["validated"] = {key: value for key, value in validated.items() if key != "conditions"}
    return row


def judge(genes: np.ndarray, cfg) -> dict[str, Any]:
    """Every part of the target for one genome at the fine step and in MuJoCo (cfg: the analysis' settings)."""
    a = analyze(genes, cfg, roughness=False)
    d = a.to_dict()
    row = {k: d[k] for k in ("fell", "t_end", "distance", "slopes_walked", "slip_median", "hip_height_min",
                             "theta1_min", "theta1_max", "stable", "max_multiplier", "contraction",
                             "push_forward", "push_backward", "steps", "period")}
    row["genes"] = [float(g) for g in genes]  # (check_target_pushes reads them)
    row["mujoco_10s"], row["mujoco_distance"] = mujoco_run(genes, cfg)
    row["fd_stable"] = (a.max_multiplier < 1.0) if a.multipliers_converged else None
    row["fit_stable"], row["fit_max_multiplier"] = a.fit_stable, a.fit_max_multiplier
    row["courses_walked"], row["courses"] = d["courses_walked"], _course_marks(d["courses"])
    check_target_pushes(row, cfg)
    row["target"] = meets_target(row)
    return row


def _course_marks(rows: list[dict[str, Any]]) -> dict[str, float | None]:
    """course name: the hip's progress on it (m) when walked, None when not."""
    return {r["course"]: (round(r["distance"], 3) if r["walked"] else None) for r in rows}


def remeasure_courses(out: Path, names: list[str]) -> None:
    """courses_walked of every stored row of these candidates (none named: of every candidate in OUT), at
    the fine step, with the current code (`cpgwalk.analysis.courses`)."""
    from cpgwalk.analysis.courses import course_sweep
    from cpgwalk.evaluation.judge import fine_config
    for name in names or [p.stem for p in sorted(out.glob("*.jsonl")) if p.stem in CANDIDATES]:
        path = out / f"{name}.jsonl"
        rows = [json.loads(x) for x in path.read_text().splitlines()]
        cfg = fine_config(load_config(overrides=candidate(name)[1]))
        for row in rows:
            courses = course_sweep(np.array(row["genes"]), cfg)
            row["courses_walked"] = sum(r["walked"] for r in courses)
            row["courses"] = _course_marks(courses)
        path.write_text("".join(json.dumps(r) + "\n" for r in rows))
        print(f"{name}: courses measured", flush=True)


def mujoco_walks(genes: np.ndarray, cfg) -> bool | None:
    """Whether the genome walks 10 s on flat ground in MuJoCo without a fall (None without the mujoco extra)."""
    return mujoco_run(genes, cfg)[0]


def mujoco_run(genes: np.ndarray, cfg) -> tuple[bool | None, float | None]:
    """(no fall in 10 s on flat ground in MuJoCo, the hip's progress there in m); (None, None) without the
    mujoco extra; a MuJoCo divergence is a fall."""
    try:
        from cpgwalk import mujoco as cm
    except ImportError:
        return None, None
    try:
        r = cm.run(genes, cfg, record_every=10)
    except cm.MujocoDiverged:
        return False, None
    return not r.fell, float(r.distance)


def remeasure(out: Path, names: list[str]) -> None:
    """For every stored row of these candidates: the return map fitted to a 40 s walk (`floquet.recorded_fit`:
    `stable` then the finite differences' answer where they converged, else the fit's) and the distance walked
    in 10 s in MuJoCo (`mujoco_distance`), with the current code."""
    from cpgwalk.analysis import floquet as fl
    for name in names:
        path = out / f"{name}.jsonl"
        rows = [json.loads(x) for x in path.read_text().splitlines()]
        cfg = load_config(overrides=candidate(name)[1])
        for row in rows:
            genes = np.array(row["genes"])
            converged = row.get("fd_stable", row["stable"])  # the finite differences' answer, kept
            row["fd_stable"] = converged
            fit = fl.recorded_fit(genes, cfg, row.get("period"))
            row["fit_stable"] = None if fit is None else fit.stable
            row["fit_max_multiplier"] = None if fit is None else fit.max_modulus
            row["fit_interval"] = None if fit is None else list(fit.interval)
            row["stable"] = converged if converged is not None else row["fit_stable"]
            row["mujoco_10s"], row["mujoco_distance"] = mujoco_run(genes, cfg)
            row["target"] = meets_target(row)
        path.write_text("".join(json.dumps(r) + "\n" for r in rows))
        print(f"{name}: stability and MuJoCo measured again", flush=True)


def measure_mujoco(out: Path, names: list[str]) -> None:
    """mujoco_10s of every stored row of these candidates that lacks it."""
    for name in names:
        path = out / f"{name}.jsonl"
        rows = [json.loads(x) for x in path.read_text().splitlines()]
        cfg = load_config(overrides=candidate(name)[1])
        for row in rows:
            if row.get("mujoco_10s") is None:
                row["mujoco_10s"] = mujoco_walks(np.array(row["genes"]), cfg)
                row["target"] = meets_target(row)
        path.write_text("".join(json.dumps(r) + "\n" for r in rows))
        print(f"{name}: MuJoCo measured", flush=True)


def remeasure_target_pushes(out: Path) -> None:
    """`check_target_pushes` for every stored row of --out whose largest push left the target's undecided."""
    for path in sorted(out.glob("*.jsonl")):
        if path.stem not in CANDIDATES:
            continue
        rows = [json.loads(x) for x in path.read_text().splitlines()]
        cfg = load_config(overrides=candidate(path.stem)[1])
        for row in rows:
            check_target_pushes(row, cfg)
            for key in ("push_forward", "push_backward"):
                if f"{key}_at_target" in row:
                    print(f"{path.stem} seed {row['seed']}: {key} {row[key]}, the target's own "
                          f"{'survived' if row[key + '_at_target'] else 'not survived'}", flush=True)
            row["target"] = meets_target(row)
        path.write_text("".join(json.dumps(r) + "\n" for r in rows))


def remeasure_pushes(out: Path) -> None:
    """push_forward / push_backward (and the target) of every stored row again, with the current code."""
    from cpgwalk.analysis import floquet as fl
    from cpgwalk.analysis import pushes as pu
    for path in sorted(out.glob("*.jsonl")):
        name = path.stem
        if name not in CANDIDATES:
            continue
        rows = [json.loads(x) for x in path.read_text().splitlines()]
        cfg = load_config(overrides=candidate(name)[1])
        for row in rows:
            genes = np.array(row["genes"])
            section = fl.section_state(genes, cfg) if not row["fell"] else None
            row["push_forward"] = pu.largest_push(genes, cfg, +1.0, section=section) if section else None
            row["push_backward"] = pu.largest_push(genes, cfg, -1.0, section=section) if section else None
            row["target"] = meets_target(row)
        path.write_text("".join(json.dumps(r) + "\n" for r in rows))
        print(f"{name}: pushes measured again", flush=True)


def summary(name: str, rows: list[dict[str, Any]]) -> str:
    def med(key: str) -> float:
        vals = [r[key] for r in rows if r[key] is not None]
        return statistics.median(vals) if vals else float("nan")
    tilt = [max(abs(r["theta1_min"]), abs(r["theta1_max"])) for r in rows]
    pushes = [min(r["push_forward"] or 0, r["push_backward"] or 0) for r in rows]
    measured = [r["mujoco_10s"] for r in rows if r.get("mujoco_10s") is not None]
    mujoco = f"{sum(measured)}/{len(measured)}" if measured else "—"
    courses = [r["courses_walked"] for r in rows if r.get("courses_walked") is not None]
    on_courses = (f"{statistics.median(courses):g} ({max(courses)})" if len(courses) == len(rows) else "—")
    far = [r for r in rows if "mujoco_distance" in r]
    mujoco_1m = (f"{sum(bool(r['mujoco_10s']) and (r['mujoco_distance'] or 0) >= TARGET['distance'] for r in far)}"
                 f"/{len(far)}") if far else "—"
    return (f"| {name} | {len(rows)} | {sum(r['slopes_walked'] == 11 for r in rows)} | "
            f"{sum(r['target'] for r in rows)} | {sum(upright_walker(r) for r in rows)} | "
            f"{statistics.median(r['slopes_walked'] for r in rows):g} | {max(r['slopes_walked'] for r in rows)} | "
            f"{statistics.median(r['steps'] for r in rows):g} | "
            f"{med('distance'):.2f} | {sum(r['fell'] for r in rows)} | {100 * med('slip_median'):.1f} | "
            f"{min(r['hip_height_min'] for r in rows):.3f} | {min(tilt):.2f}–{max(tilt):.2f} | "
            f"{sum(r['stable'] is True for r in rows)}/{sum(r['stable'] is False for r in rows)} | "
            f"{statistics.median(pushes):.3f} | {on_courses} | {mujoco} | {mujoco_1m} | "
            f"{statistics.median(r['wall_s'] for r in rows):.0f} |")


HEADER = ("| candidate | seeds | all 11 slopes | target met | upright walker on flat | median slopes walked | "
          "most slopes walked | median steps on flat | "
          "median flat distance (m) | "
          "fell on flat | median stance slip (cm) | lowest hip, any seed (m) | max abs theta1 (rad) | stable yes/no | "
          "median push (N s) | median courses walked, of 16 (most) | walks 10 s in MuJoCo | >= 1 m in MuJoCo | "
          "wall per run (s) |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("candidates", nargs="*", help="names of CANDIDATES to run (none: only print the table of "
                    "those measured in --out)")
    ap.add_argument("--seeds", default="0-9", help="A-B or a comma list")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--generations", type=int, default=30)
    ap.add_argument("--population", type=int, default=200)
    ap.add_argument("--out", default=str(Path(__file__).parents[1] / "study"))
    ap.add_argument("--figure", metavar="STEM", help="also draw slopes walked and flat distance per seed and "
                    "candidate as STEM.png / STEM.pdf (viz extra)")
    ap.add_argument("--mujoco", action="store_true", help="measure walks-10-s-in-MuJoCo for the stored rows of "
                    "the named candidates that lack it, instead of evolving")
    ap.add_argument("--remeasure", action="store_true", help="measure stability (the return map's fit) and the "
                    "MuJoCo distance of the stored rows of the named candidates again, instead of evolving")
    ap.add_argument("--remeasure-courses", action="store_true", help="measure the courses whose slope changes "
                    "along the way for the stored rows of the named candidates (none: all in --out), instead of "
                    "evolving")
    ap.add_argument("--remeasure-target-pushes", action="store_true",
                    help="try the target's push itself where a stored largest push left it undecided (within the "
                         "bisection's 1/256 N s below it)")
    ap.add_argument("--remeasure-pushes", action="store_true",
                    help="measure the pushes of every stored best genome again (after a change of the push test)")
    args = ap.parse_args()
    unknown = [c for c in args.candidates if c not in CANDIDATES]
    if unknown:
        ap.error(f"unknown candidate {unknown[0]!r}: choose from {', '.join(CANDIDATES)}")
    if "-" in args.seeds:
        lo, hi = args.seeds.split("-")
        seeds = list(range(int(lo), int(hi) + 1))
    else:
        seeds = [int(s) for s in args.seeds.split(",")]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.remeasure_pushes:
        remeasure_pushes(out)
    if args.remeasure_target_pushes:
        remeasure_target_pushes(out)
        return
    if args.remeasure_courses:
        remeasure_courses(out, args.candidates)
        return
    if args.mujoco:
        measure_mujoco(out, args.candidates)
        return
    if args.remeasure:
        remeasure(out, args.candidates)
        return
    lines = []
    if not args.candidates:  # the table of every candidate measured so far
        for name in CANDIDATES:
            path = out / f"{name}.jsonl"
            if path.exists():
                rows = [json.loads(x) for x in path.read_text().splitlines()]
                lines.append(summary(name, [r for r in rows if r["seed"] in seeds]))
    for name in args.candidates:
        path = out / f"{name}.jsonl"
        rows = [json.loads(x) for x in path.read_text().splitlines()] if path.exists() else []
        done = {r["seed"] for r in rows}
        for seed in seeds:
            if seed in done:
                continue
            row = run_seed(name, seed, args.threads, args.generations, args.population, judged_rows(out))
            rows.append(row)
            with open(path, "a") as fh:
                fh.write(json.dumps(row) + "\n")
            print(f"{name} seed {seed}: {row['distance']:.2f} m, fell {row['fell']}, "
                  f"{row['slopes_walked']}/11 slopes, slip {row['slip_median']}, hip {row['hip_height_min']:.3f}, "
                  f"theta1 {row['theta1_min']:.2f}..{row['theta1_max']:.2f}, stable {row['stable']}, "
                  f"target {row['target']} ({row['wall_s']} s)", flush=True)
        lines.append(summary(name, [r for r in rows if r["seed"] in seeds]))
    print(HEADER)
    print("\n".join(lines))
    if args.figure:
        figure(out, seeds, args.figure)


def figure(out: Path, seeds: list[int], stem: str) -> None:
    """Slopes walked (of 11) and flat-ground distance of each seed's best, one row per candidate."""
    from cpgwalk.viz import new_figure, save_figure
    names = [n for n in CANDIDATES if (out / f"{n}.jsonl").exists()]
    fig = new_figure(9, 0.32 * len(names) + 1.2)
    ax_s, ax_d = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for y, name in enumerate(names):
        rows = [json.loads(x) for x in (out / f"{name}.jsonl").read_text().splitlines()]
        rows = [r for r in rows if r["seed"] in seeds]
        jitter = np.linspace(-0.25, 0.25, max(len(rows), 1))
        for j, r in zip(jitter, rows, strict=False):
            colour = "tab:red" if r["fell"] else "black"
            ax_s.plot(r["slopes_walked"], y + j, "o", ms=3, color=colour)
            ax_d.plot(r["distance"], y + j, "o", ms=3, color=colour)
    for ax in (ax_s, ax_d):
        ax.set_yticks(range(len(names)))
        ax.set_yticklabels(names if ax is ax_s else [], fontsize=7)
        ax.invert_yaxis()
        ax.grid(axis="x", alpha=0.3)
    ax_s.set_xlim(-0.5, 11.5)
    ax_s.set_xlabel("slopes walked, of -5..+5 deg")
    ax_d.set_xlabel("flat: hip progress in 10 s (m); red: fell")
    fig.tight_layout()
    for path in save_figure(fig, stem):
        print(path)


if __name__ == "__main__":
    main()
