"""The checks that involve more than one value of one configuration (`check_whole`, run on every
configuration made) and of a configuration as given (`check_whole_steps`). None of them builds a
configuration: the checks that do (the corners of [vary]'s box, a search's scorable configuration) are
beside `Config.under_conditions` (`resolve.check_vary_corners`, `conditions`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..errors import ConfigError
from ..spec.optimizers import quality_diversity
from .sections import BATTERY_PUSH_PHASES, VARIED
from .values import plain

if TYPE_CHECKING:
    from .resolve import Config

MAX_STEPS_PER_EVALUATION = 10**9
MAX_CELLS = 10**6  # a quality-diversity archive's cells (its arrays: about 300 bytes a cell)


def check_whole(cfg: Config) -> None:
    """Checks that involve more than one value."""
    t = cfg.terrain
    if len(t.fourier_a) != len(t.fourier_b):
        raise ConfigError(f"terrain.fourier_b has {len(t.fourier_b)} values but terrain.fourier_a has "
                          f"{len(t.fourier_a)}: they must be the same length")
    if len(t.step_x) != len(t.step_height):
        raise ConfigError(f"terrain.step_height has {len(t.step_height)} values but terrain.step_x has "
                          f"{len(t.step_x)}: they must be the same length")
    if len(t.ramp_x) != len(t.ramp_slope):
        raise ConfigError(f"terrain.ramp_slope has {len(t.ramp_slope)} values but terrain.ramp_x has "
                          f"{len(t.ramp_x)}: they must be the same length")
    if any(b <= a for a, b in zip(t.ramp_x, t.ramp_x[1:], strict=False)):
        raise ConfigError(f"terrain.ramp_x = {list(t.ramp_x)!r} is invalid: the positions must increase")
    ev = cfg.evaluation
    if ev.dt > ev.duration:
        raise ConfigError(f"evaluation.dt = {ev.dt!r} is invalid: must be <= evaluation.duration ({ev.duration})")
    warm_steps = cfg.cpg.warmup / ev.dt
    body_steps = ev.duration / ev.dt
    if warm_steps + body_steps > MAX_STEPS_PER_EVALUATION:
        raise ConfigError(
            f"evaluation.dt = {ev.dt!r} makes one evaluation {warm_steps:.3g} warm-up steps (cpg.warmup = "
            f"{cfg.cpg.warmup!r} s) + {body_steps:.3g} body steps (evaluation.duration = {ev.duration!r} s): "
            f"at most {MAX_STEPS_PER_EVALUATION:.0e} steps in all (about 20 s of one core); raise evaluation.dt "
            "or shorten cpg.warmup / evaluation.duration")
    if ev.fine_dt > ev.dt * (1 + 1e-12):
        raise ConfigError(f"evaluation.fine_dt = {ev.fine_dt!r} is invalid: must be <= evaluation.dt ({ev.dt!r} s), "
                          "the step it judges (set both, e.g. --dt 5e-6 --set evaluation.fine_dt=5e-6)")
    if ev.score_from_touchdown > 0 and ev.fitness != "hip":
        raise ConfigError(f"evaluation.score_from_touchdown = {ev.score_from_touchdown!r} is invalid with "
                          f"evaluation.fitness = {ev.fitness!r}: it counts the hip's progress (fitness = hip)")
    most = max_touchdowns(ev.duration - cfg.start.hold)
    if ev.score_from_touchdown > most:
        from ..spec.descriptors import MIN_SWING
        raise ConfigError(f"evaluation.score_from_touchdown = {ev.score_from_touchdown!r} is invalid: at most {most} "
                          f"alternating touchdowns fit in the {ev.duration - cfg.start.hold:g} s after the hold "
                          f"(a touchdown follows at least {MIN_SWING} s in the air)")
    if ev.score_after > 0:
        if ev.fitness != "hip":
            raise ConfigError(f"evaluation.score_after = {ev.score_after!r} is invalid with evaluation.fitness = "
                              f"{ev.fitness!r}: it counts the hip's progress (fitness = hip)")
        if not cfg.start.hold + ev.score_after < ev.duration:
            raise ConfigError(f"evaluation.score_after = {ev.score_after!r} is invalid: start.hold "
                              f"({cfg.start.hold} s) + score_after must be < evaluation.duration ({ev.duration} s)")
    lo, hi = cfg.body.hip_range
    if not lo <= cfg.start.hip_angle <= hi:
        raise ConfigError(f"start.hip_angle = {cfg.start.hip_angle!r} is invalid: must lie in body.hip_range "
                          f"[{lo}, {hi}]")
    ob = cfg.objective
    if ob.push_impulse != 0.0:
        check_push_window(cfg, "objective.push_time", ob.push_time, ob.push_time, ob.push_time, cfg.start.hold,
                          "the push", "start.hold")
    check_pushes(cfg)
    check_push_train(cfg)
    split = cfg.start.hip_split
    if not _hips_in_range(cfg, split):
        raise ConfigError(f"start.hip_split = {split!r} is invalid: both hips (start.hip_angle +- split/2) must lie "
                          f"in body.hip_range [{lo}, {hi}]")
    lo, hi = cfg.body.knee_range
    if not lo <= cfg.start.knee_angle <= hi:
        raise ConfigError(f"start.knee_angle = {cfg.start.knee_angle!r} is invalid: must lie in "
                          f"body.knee_range [{lo}, {hi}]")
    qd = cfg.qd
    for name in ("ranges", "bins"):
        if len(getattr(qd, name)) != len(qd.descriptors):
            raise ConfigError(f"qd.{name} = {plain(getattr(qd, name))!r} is invalid: one entry per descriptor of "
                              f"qd.descriptors ({len(qd.descriptors)})")
    if quality_diversity(cfg.ga.optimizer) and cfg.ga.population % qd.emitters:
        raise ConfigError(f"qd.emitters = {qd.emitters!r} is invalid: must divide ga.population "
                          f"({cfg.ga.population}) into equal batches")
    check_vary(cfg)
    g = cfg.genome
    if g.body:
        gap = cfg.start.hip_height - (cfg.body.l1 + cfg.body.l2)
        if not gap > 0:
            raise ConfigError(f"genome.body = true needs the feet above the ground at placing: start.hip_height "
                              f"({cfg.start.hip_height} m) must exceed body.l1 + body.l2 "
                              f"({cfg.body.l1 + cfg.body.l2:.4g} m), the gap every evolved body is placed with")
        # against the [body] leg and the longest evolved one: an evolved body becomes the [body] of the
        # configuration it is measured under (cpg.genome.evolved_config), which must pass this check too
        shortest = g.body_l1_range[0] + g.body_l2_range[0]
        longest = max(cfg.body.l1 + cfg.body.l2, g.body_l1_range[1] + g.body_l2_range[1])
        if shortest < 0.5 * longest:
            raise ConfigError(f"genome.body_l1_range = {list(g.body_l1_range)!r} and genome.body_l2_range = "
                              f"{list(g.body_l2_range)!r} are invalid: the shortest leg ({shortest:.4g} m) must be "
                              f"at least half the longest, of the ranges and the [body] leg ({longest:.4g} m), "
                              "to stand over the posture limits")
    cells = math.prod(qd.bins)
    if cells > MAX_CELLS:
        raise ConfigError(f"qd.bins = {list(qd.bins)!r} is invalid: {cells} cells, at most {MAX_CELLS}")


def check_pushes(cfg: Config) -> None:
    """objective.pushes against the other pushes and the evaluation's times: every push lands after the
    (longest) hold and before evaluation.duration."""
    ob, v = cfg.objective, cfg.vary
    if not ob.pushes:
        return
    if ob.push_impulse != 0.0:
        raise ConfigError(f"objective.pushes = {plain(ob.pushes)!r} is invalid with objective.push_impulse = "
                          f"{ob.push_impulse!r}: choose one (a push of objective.pushes may be [0, t], none)")
    in_stage_with_vary = _objective_pushes_beside_vary(cfg)
    if (v.push_impulse or v.push_time) and in_stage_with_vary:
        raise ConfigError(f"objective.pushes = {plain(ob.pushes)!r} is invalid with vary.push_impulse or "
                          f"vary.push_time set: the objective's pushes replace the drawn one (choose one, or "
                          f"incremental.objective_pushes = false to keep objective.pushes in the first stage)")
    hold = v.hold[1] if v.hold and in_stage_with_vary else cfg.start.hold
    times = _pushed_times(ob.pushes)
    if times:
        check_push_window(cfg, "objective.pushes", plain(ob.pushes), min(times), max(times), hold, "every push",
                          f"the {'longest ' if hold != cfg.start.hold else ''}hold")


def check_push_train(cfg: Config) -> None:
    """objective.push_count > 1: a push to repeat, no push drawn by [vary] in the same stage (the drawn push is
    one push), and the train's last push before evaluation.duration."""
    ob, v = cfg.objective, cfg.vary
    if ob.push_count < 2:
        return
    times = _pushed_times(ob.pushes) or ([ob.push_time] if ob.push_impulse != 0.0 else [])
    if not times:
        raise ConfigError(f"objective.push_count = {ob.push_count!r} is invalid: there is no push to repeat (set "
                          f"objective.push_impulse or objective.pushes, or objective.push_count = 1)")
    if (v.push_impulse or v.push_time) and _objective_pushes_beside_vary(cfg):
        raise ConfigError(f"objective.push_count = {ob.push_count!r} is invalid with vary.push_impulse or "
                          f"vary.push_time set: the drawn push is one push (choose one, or "
                          f"incremental.objective_pushes = false to keep the train in the first stage)")
    step = max(cfg.evaluation.dt, cfg.evaluation.fine_dt)
    if ob.push_interval < step:
        raise ConfigError(f"objective.push_interval = {ob.push_interval!r} is invalid with objective.push_count = "
                          f"{ob.push_count!r}: the pushes must be at least one time step ({step:g} s) apart")
    last = max(times) + (ob.push_count - 1) * ob.push_interval
    if not last < cfg.evaluation.duration:
        raise ConfigError(f"objective.push_count = {ob.push_count!r} is invalid with objective.push_interval = "
                          f"{ob.push_interval!r}: the last push lands at {last:g} s, which must be before "
                          f"evaluation.duration ({cfg.evaluation.duration} s)")


def _objective_pushes_beside_vary(cfg: Config) -> bool:
    """Whether objective.pushes and the push train apply in a stage that [vary] draws conditions in: one stage,
    or the second too (incremental.objective_pushes)."""
    return cfg.incremental.objective_pushes or not cfg.incremental.generations


def _pushed_times(pushes) -> list[float]:
    """The times (s) of objective.pushes' pushes, those of impulse 0 (none) left out."""
    return [time for impulse, time in pushes if impulse != 0.0]


def check_push_window(cfg: Config, key: str, value, first: float, last: float, hold: float, pushes: str,
                      after: str) -> None:
    """ConfigError naming `key` unless every push, landing at first..last s, lands after `hold` (s; named
    `after`) and before evaluation.duration."""
    if not (hold < first and last < cfg.evaluation.duration):
        raise ConfigError(f"{key} = {value!r} is invalid: {pushes} must land after {after} ({hold} s) and before "
                          f"evaluation.duration ({cfg.evaluation.duration} s)")


def check_select(cfg: Config) -> None:
    """[select]'s values against each other and [vary]: what the choice of best.json can act on."""
    sel = cfg.select
    if sel.candidates != "population" and sel.battery == "none":
        raise ConfigError(f"select.candidates = {sel.candidates!r} is set but select.battery = 'none': the candidates "
                          f"are the battery's (set select.battery, or select.candidates = 'population')")
    if sel.gate and sel.battery != "target":
        raise ConfigError(f"select.gate = true is set but select.battery = {sel.battery!r}: the gate is the target "
                          f"battery's (set select.battery = 'target', or select.gate = false)")
    if sel.battery != "none" and not cfg.vary.conditions:
        raise ConfigError(f"select.battery = {sel.battery!r} is invalid with vary.conditions = 0: the battery judges "
                          f"a run under varied conditions (set vary.conditions >= 1 and a range, or select.battery = "
                          f"'none')")


def check_vary(cfg: Config) -> None:
    """[vary]'s checks that involve other sections: every drawn condition set must be a valid configuration."""
    v = cfg.vary
    varied = [name for name in VARIED if getattr(v, name)]
    check_select(cfg)
    if not v.conditions:
        if varied:
            raise ConfigError(f"vary.{varied[0]} = {plain(getattr(v, varied[0]))!r} is set but vary.conditions = 0: "
                              f"set vary.conditions >= 1 (or vary.{varied[0]} = [])")
        return
    if not varied:
        raise ConfigError(f"vary.conditions = {v.conditions} is invalid: no range of vary is set (one of "
                          f"{', '.join('vary.' + n for n in VARIED)})")
    if v.slope and cfg.objective.slopes:
        raise ConfigError(f"vary.slope = {list(v.slope)!r} is invalid with objective.slopes set: choose one")
    hold_max = v.hold[1] if v.hold else cfg.start.hold
    if v.push_impulse or cfg.objective.push_impulse:
        lo, hi = v.push_time or (cfg.objective.push_time, cfg.objective.push_time)
        check_push_window(cfg, "vary.push_time", [lo, hi], lo, hi, hold_max, "every push", "the longest hold")
    if v.hip_split and not _hips_in_range(cfg, max(abs(s) for s in v.hip_split)):
        lo, hi = cfg.body.hip_range
        raise ConfigError(f"vary.hip_split = {list(v.hip_split)!r} is invalid: both hips (start.hip_angle +- "
                          f"split/2) must lie in body.hip_range [{lo}, {hi}]")


def max_touchdowns(seconds: float) -> int:
    """The most alternating touchdowns there can be in `seconds`: each foot's touchdowns are at least
    MIN_SWING s apart (a touchdown ends that long in the air: `cpgwalk.core.step`), both feet count."""
    from ..spec.descriptors import MIN_SWING
    return 2 * (int(max(seconds, 0.0) / MIN_SWING) + 1)


def _hips_in_range(cfg: Config, split: float) -> bool:
    """Both hips at placing, start.hip_angle +- split / 2, within body.hip_range."""
    lo, hi = cfg.body.hip_range
    return lo <= cfg.start.hip_angle - abs(split) / 2 and cfg.start.hip_angle + abs(split) / 2 <= hi


def check_whole_steps(cfg: Config) -> None:
    """A configuration given (`load_config`): evaluation.duration and start.hold whole numbers of both
    evaluation.dt and evaluation.fine_dt, so that the search and the judging run the same body time. (The
    holds [vary] draws are rounded to the nearest step.)"""
    ev = cfg.evaluation
    for key, seconds in (("evaluation.duration", ev.duration), ("start.hold", cfg.start.hold)):
        for step_key, step in (("evaluation.dt", ev.dt), ("evaluation.fine_dt", ev.fine_dt)):
            n = seconds / step
            if abs(n - round(n)) > 1e-6 * max(1.0, n):
                raise ConfigError(f"{key} = {seconds!r} is invalid: must be a whole number of {step_key} "
                                  f"({step!r} s): {n:.6g} steps")


def check_stages(cfg: Config) -> None:
    """A run's options that act on its second stage (incremental.generations > 0), checked before the run (the
    second stage's own configuration is a run of one stage that keeps them)."""
    if cfg.incremental.generations:
        return
    if cfg.select.candidates == "run":
        raise ConfigError("select.candidates = 'run' is invalid with incremental.generations = 0: the run's "
                          "first stage is what it adds to the candidates (set incremental.generations > 0, or "
                          "select.candidates = 'population')")


def check_battery(cfg: Config) -> None:
    """What a run that validates on the target's battery needs, checked before it starts (not by every
    configuration: a run's configuration simulated for a shorter time is still a valid one): the
    battery's pushes (select.push at objective.push_time + BATTERY_PUSH_PHASES) must land after the
    longest hold and before the end of the evaluation."""
    v, sel = cfg.vary, cfg.select
    if not (v.conditions and sel.battery == "target" and sel.push):
        return
    hold_max = v.hold[1] if v.hold else cfg.start.hold
    push_time = cfg.objective.push_time
    first, last = push_time + BATTERY_PUSH_PHASES[0], push_time + BATTERY_PUSH_PHASES[-1]
    if not (hold_max < first and last < cfg.evaluation.duration):
        raise ConfigError(f"objective.push_time = {cfg.objective.push_time!r} is invalid with select.battery = "
                          f"'target': its pushes land at {first:g}-{last:g} s, which must be after the longest "
                          f"hold ({hold_max} s) and before evaluation.duration ({cfg.evaluation.duration} s) "
                          f"(or set select.push = 0)")
