"""A gait analysed whole: one evaluation recorded at the fine step and measured (`gait.measure`), with the
slopes, the return map's multipliers and a long walk's answer (`floquet`, `orbits`), the pushes and the
roughness (`pushes`) and the courses (`courses`) it walks. docs/analysis.md defines every quantity."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..config import Config
from . import floquet as fl
from . import pushes as pu
from .gait import RECORD_INTERVAL, GaitAnalysis, Simulator, measure
from .orbits import orbit_answer


def analyze(subject: Any, config: Config, slopes: Sequence[float] | None = tuple(range(-5, 6)),
            record_every: int | None = None, stability: bool = True, pushes: bool = True,
            roughness: bool = True, rollout=None, simulator: Simulator | None = None,
            courses: bool = True) -> GaitAnalysis:
    """Record one evaluation of `subject` (a `Network` or genes) under `config` at its fine step
    (evaluation.fine_dt: `cpgwalk.evaluation.judge.fine_config`) and measure it. When `config` searches
    at a coarser evaluation.dt, the evaluation there is compared with the fine one and a gait whose
    fall or distance differs is flagged (`same_at_search_dt` false: it depends on the time step).
    `slopes` (degrees; None for none) are each simulated as well (a slope is walked with no fall and
    at least `spec.target.WALKED` m of hip progress); `stability`: the Floquet multipliers of the return map
    at right touchdown; `pushes`: the largest horizontal pushes at the hip survived and the gait sensitivity
    norm of a push; `roughness`: the
    largest rough-terrain amplitude walked (`cpgwalk.analysis.pushes`); `courses`: the courses whose slope
    changes along the way that it walks (`cpgwalk.analysis.courses`). record_every: steps between
    recorded states (None: RECORD_INTERVAL of body time). `rollout`: the recorded evaluation of
    `subject` at the fine step, if the caller has it already (it is not simulated again).
    `simulator`: what evaluates `subject` under a configuration, recording every so many steps, in place
    of `simulate` (e.g. the genome with a trained policy, `cpgwalk.envs.policy`). Everything is measured
    through it alike, but for the Floquet multipliers (they perturb the evaluation's full state, which
    only `simulate`'s kernels expose) and the pushes, which land through the objective's push at the same
    times as `pushes.largest_push`'s (`pushes.largest_push_through`)."""
    from ..cpg.genome import Network, evolved_config
    from ..evaluation.judge import coarser, fine_config, same_outcome
    from ..evaluation.simulate import record_interval
    from .stats import simulator_of, slope_sweep
    if config.genome.body and not isinstance(subject, Network):
        config = evolved_config(subject, config)  # the measures that use the body (standing height) see its own
    search = config
    config = fine_config(config)
    every = record_every or record_interval(config, RECORD_INTERVAL)
    run = simulator_of(subject, simulator)
    r = rollout if rollout is not None else run(config, every)
    result = measure(r.data, config, r.fell, r.t_end)
    result.dt = config.evaluation.dt
    if coarser(search):
        there = run(search, record_interval(search, RECORD_INTERVAL))
        result.search_dt, result.search_fell = search.evaluation.dt, there.fell
        result.search_distance = there.distance
        result.same_at_search_dt = same_outcome(there.fell, there.distance, r.fell, result.distance)
    if slopes is not None:
        result.slopes = [{key: row[key] for key in ("slope", "fell", "distance", "walked")}
                         for row in slope_sweep(subject, config, list(slopes), simulator=simulator)]
    # the Floquet multipliers and the state pushes need the evaluation's full state: `simulate`'s alone
    section = fl.section_state(subject, config) if simulator is None and (stability or pushes) else None
    if stability and section is not None:
        st = fl.floquet(subject, config, strides=result.period or 1, section=section)
        if st is not None:
            result.multipliers = [[float(v.real), float(v.imag)] for v in st.multipliers]
            result.max_multiplier = st.max_modulus
            result.max_multiplier_check = st.max_modulus_check
            result.multipliers_converged = st.converged
            result.stable = (st.max_modulus < 1.0) if st.converged else None
    if stability and (section is not None or simulator is not None):
        fit = fl.recorded_fit(subject, config, result.period, simulator=simulator)
        if fit is not None:
            result.fit_pairs, result.fit_max_multiplier = fit.pairs, fit.max_modulus
            result.fit_interval, result.fit_stable = list(fit.interval), fit.stable
            result.fit_converged_orbit, result.fit_fell_at = fit.converged_orbit, fit.fell_at
            if not result.multipliers_converged:
                result.stable = fit.stable
    if stability and (section is not None or simulator is not None):  # what a long walk shows (`orbits`)
        def walk(cfg: Config) -> tuple[bool, float, np.ndarray, float]:
            if simulator is None:  # the section states at the touchdowns' own steps
                return fl.section_walk(subject, cfg)
            rr = run(cfg, record_interval(cfg, RECORD_INTERVAL))  # a simulator's: at its record's rows
            return rr.fell, rr.t_end, np.array(measure(rr.data, cfg, rr.fell, rr.t_end).section), 0.0
        answer = orbit_answer(walk, config, result.stable)
        if answer is not None:
            result.stable, result.orbit = answer.stable, answer.kind
            finite = answer.mismatch is not None and math.isfinite(answer.mismatch)
            result.orbit_mismatch = answer.mismatch if finite else None
            result.orbit_separation = list(answer.separation) if answer.separation else None
    if pushes and simulator is not None:
        result.push_forward = pu.largest_push_through(simulator, config, +1.0)
        result.push_backward = pu.largest_push_through(simulator, config, -1.0)
    elif pushes and section is not None:
        result.push_forward = pu.largest_push(subject, config, +1.0, section=section)
        result.push_backward = pu.largest_push(subject, config, -1.0, section=section)
        result.gait_sensitivity = pu.gait_sensitivity(subject, config, section=section)
    if roughness:
        result.roughness = pu.largest_roughness(subject, config, simulator=simulator)
    if courses:
        from .courses import course_sweep
        result.courses = course_sweep(subject, config, simulator=simulator)
    return result
