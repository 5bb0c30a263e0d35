"""The choice of best.json after the last generation (`[select]`, docs/howto/robust.md, "The choice of the
best"): the candidate that counts the most of a battery of conditions at the fine step, then the highest mean
fitness over it; with the gait gate, among the candidates that walk like the target's walker."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..config import BATTERY_PUSH_PHASES, ONE_PUSH, Config
from ..errors import CpgwalkError
from ..evaluation.protocol import EvaluationResult, Evaluator
from ..evaluation.vary import condition_config
from ..spec.descriptors import DESCRIPTORS
from ..spec.target import GATE, WALKED

VALIDATED = ("slope", "hold", "hip_height", "hip_split", "theta1", "push_impulse", "mu", "mass_scale")
START_QUANTITIES = ("hold", "hip_height", "hip_split", "theta1")


def battery_size(config: Config) -> int:
    """How many condition sets `validation_conditions` holds."""
    return len(validation_conditions(config))


def validation_conditions(config: Config) -> list[dict[str, Any]]:
    """select.battery's conditions. bounds: the configured conditions ({}), then each
    varied quantity of VALIDATED at the low and at the high end of its whole range, the others as
    configured. target: the configured conditions, every whole degree of vary.slope's range but the
    configured slope, pushes of +-select.push at objective.push_time + BATTERY_PUSH_PHASES, and each varied
    start quantity at either end."""
    v, battery_kind = config.vary, config.select.battery
    battery: list[dict[str, Any]] = [{}]
    if battery_kind == "bounds":
        for name in VALIDATED:
            bounds = getattr(v, name)
            if bounds:
                battery += [{name: float(bounds[0])}, {name: float(bounds[1])}]
        return battery
    if v.slope:
        battery += [{"slope": float(d)} for d in range(math.ceil(v.slope[0]), math.floor(v.slope[1]) + 1)
                    if float(d) != config.terrain.slope]
    if config.select.push:
        battery += [{"push_impulse": sign * config.select.push, "push_time": config.objective.push_time + phase}
                    for sign in (1.0, -1.0) for phase in BATTERY_PUSH_PHASES]
    for name in START_QUANTITIES:
        bounds = getattr(v, name)
        if bounds:
            battery += [{name: float(bounds[0])}, {name: float(bounds[1])}]
    return battery


def validated_choice(genes: np.ndarray, config: Config, inner_for: Callable[[Config], Evaluator]
                     ) -> tuple[int, dict[str, Any]]:
    """The index of the genome that counts the most of `validation_conditions` (select.battery = bounds: those
    it survives, no fall; target: those it walks, no fall and a fitness >= WALKED), then has the highest
    mean fitness over them, and a record of the choice. With select.gate the choice is among the
    genomes that pass `gait_gate` (every genome when none does), and the rest of the battery is evaluated
    on those alone: the choice ranks them first whatever the others score. objective.pushes and the push
    train are off in the battery (its own pushes are the target's)."""
    battery = validation_conditions(config)
    # the battery is the target's test, each condition measured as it is: not under objective.pushes too
    config = config.replace(objective=ONE_PUSH)

    def evaluate_under(drawn: dict[str, Any], subset: np.ndarray) -> EvaluationResult:
        with inner_for(condition_config(config, drawn)) as inner:
            return inner.evaluate(subset)
    first = evaluate_under(battery[0], genes)  # the configured conditions
    passed = gait_gate(first) if config.select.gate else np.ones(genes.shape[0], dtype=bool)
    among = np.flatnonzero(passed) if passed.any() else np.arange(genes.shape[0])  # the choice is among these
    results = [first.subset(among)] + [evaluate_under(drawn, genes[among]) for drawn in battery[1:]]
    counted = ~np.stack([r.fell for r in results])
    if config.select.battery == "target":
        counted &= np.stack([r.fitness for r in results]) >= WALKED
    survived = counted.sum(axis=0)
    mean = np.stack([r.fitness for r in results]).mean(axis=0)
    mean = np.where(np.isfinite(mean), mean, -np.inf)
    chosen = int(np.lexsort((-mean, -survived))[0])
    best = int(among[chosen])
    record = {"conditions": battery, "survived": int(survived[chosen]), "of": len(battery),
              "mean_fitness": float(mean[chosen]), "candidates": int(genes.shape[0]), "battery": config.select.battery}
    if config.select.gate:
        record["gate"] = {"passed": bool(passed[best]), "candidates_passed": int(passed.sum())}
    return best, record




def gait_gate(flat: EvaluationResult) -> np.ndarray:
    """select.gate's test of each genome under the configured conditions (`GATE`, from the
    kernels' descriptors): no fall, a fitness >= 1 m, >= 10 touchdowns, |theta1| <= 0.6 rad, a mean
    hip height >= 0.12 m, <= 0.2 m slid a metre of progress (planted walkers slide < 0.15, sliders
    > 0.4 in the study's bests)."""
    if flat.descriptors is None:
        raise CpgwalkError("select.gate needs the gait descriptors, which this evaluator does not compute")
    d = {name: flat.descriptors[:, DESCRIPTORS.index(name)] for name in ("touchdowns", "tilt_max", "hip_height",
                                                                          "slip_per_m")}
    return (~flat.fell & (flat.fitness >= GATE["distance"]) & (d["touchdowns"] >= GATE["touchdowns"])
            & (d["tilt_max"] <= GATE["tilt_max"]) & (d["hip_height"] >= GATE["hip_height"])
            & (d["slip_per_m"] <= GATE["slip_per_m"]))
