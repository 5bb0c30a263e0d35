"""Each configuration value's check: (key, value) -> the value converted, or ConfigError naming the key,
the value and what is allowed; and `spec_field`, the dataclass field that carries a value's documentation,
unit and check."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NoReturn

from ..errors import ConfigError
from ..spec.genes import NEURONS, WEIGHT_NAMES
from ..spec.optimizers import OPTIMIZERS

# the coarsest step vary.dt may draw: the largest the time-step study supports for any preset (robust's: the
# ranking of its genomes by distance and slopes walked kept within 0.05 of a finer step's; docs/model.md §10)
VARY_DT_MAX = 1e-4

Check = Callable[[str, Any], Any]  # (key, value) -> the value converted, or ConfigError


def fail(key: str, value: Any, allowed: str) -> NoReturn:
    raise ConfigError(f"{key} = {value!r} is invalid: {allowed}")


def number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(key, value, "must be a number")
    value = float(value)
    if math.isnan(value):
        fail(key, value, "must be a number, not nan")
    return value


def positive(key: str, value: Any) -> float:
    """> 0 and finite."""
    value = number(key, value)
    if not (value > 0 and math.isfinite(value)):
        fail(key, value, "must be > 0 and finite")
    return value


def nonnegative(key: str, value: Any) -> float:
    """>= 0 and finite."""
    value = number(key, value)
    if not value >= 0 or math.isinf(value):
        fail(key, value, "must be >= 0 and finite")
    return value


def nonnegative_or_inf(key: str, value: Any) -> float:
    """>= 0, inf allowed."""
    value = number(key, value)
    if not value >= 0:
        fail(key, value, "must be >= 0 (inf allowed)")
    return value


def positive_or_inf(key: str, value: Any) -> float:
    """> 0, inf allowed."""
    value = number(key, value)
    if not value > 0:
        fail(key, value, "must be > 0 (inf allowed)")
    return value


def finite(key: str, value: Any) -> float:
    value = number(key, value)
    if not math.isfinite(value):
        fail(key, value, "must be finite")
    return value


def unit_interval(key: str, value: Any) -> float:
    """In [0, 1]."""
    value = number(key, value)
    if not 0 <= value <= 1:
        fail(key, value, "must be in [0, 1]")
    return value


def slope_degrees(key: str, value: Any) -> float:
    value = number(key, value)
    if not -45 < value < 45:
        fail(key, value, "must be in (-45, 45) degrees")
    return value


def margin_degrees(key: str, value: Any) -> float:
    value = number(key, value)
    if not 0 <= value < 45:
        fail(key, value, "must be in [0, 45) degrees")
    return value


def boolean(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        fail(key, value, "must be true or false")
    return value


def whole(low: int, high: int | None = None) -> Check:
    """A whole number >= low (and <= high, where given)."""
    def check(key: str, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value:
            fail(key, value, "must be a whole number")
        value = int(value)
        if value < low:
            fail(key, value, f"must be >= {low}")
        if high is not None and value > high:
            fail(key, value, f"must be at most {high}")
        return value
    return check


def text(key: str, value: Any) -> str:
    if not isinstance(value, str):
        fail(key, value, "must be a string")
    return value


def one_of(*choices: str) -> Check:
    def check(key: str, value: Any) -> str:
        if value not in choices:
            fail(key, value, "allowed: " + ", ".join(choices))
        return value
    check.choices = choices  # type: ignore[attr-defined]
    return check


class _Names:
    """The names a check allows, read afresh each time (a registry that can grow)."""

    def __init__(self, names: Callable[[], tuple[str, ...]]):
        self.names = names

    def __iter__(self):
        return iter(self.names())


def optimizer_name(second_stage: bool = False) -> Check:
    """A name of the optimizer registry (`cpgwalk.spec.optimizers`); second_stage: one that can run the
    second stage of [incremental]."""
    def names() -> tuple[str, ...]:
        return tuple(name for name, spec in OPTIMIZERS.items() if spec.second_stage or not second_stage)

    def check(key: str, value: Any) -> str:
        if value not in names():
            fail(key, value, "allowed: " + ", ".join(names()))
        return value
    check.choices = _Names(names)  # type: ignore[attr-defined]
    return check


def floats_list(key: str, value: Any) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                                    for v in value):
        fail(key, value, "must be a list of numbers")
    vals = tuple(float(v) for v in value)
    if any(not math.isfinite(v) for v in vals):
        fail(key, value, "every number must be finite")
    return vals


def floats(key: str, value: Any) -> tuple[float, ...]:
    """A list of finite numbers."""
    return floats_list(key, value)


def slopes_degrees(key: str, value: Any) -> tuple[float, ...]:
    """A list of slopes, each in (-45, 45) degrees."""
    vals = floats_list(key, value)
    if any(not -45 < v < 45 for v in vals):
        fail(key, value, "every slope must be in (-45, 45) degrees")
    return vals


def eight(key: str, value: Any) -> tuple[float, ...]:
    """Eight finite numbers, one per neuron."""
    vals = floats_list(key, value)
    if len(vals) != 8:
        fail(key, value, "must be 8 numbers, one per neuron")
    return vals


def interval(key: str, value: Any) -> tuple[float, float]:
    """[low, high] with low < high."""
    vals = floats_list(key, value)
    if len(vals) != 2 or not vals[0] < vals[1]:
        fail(key, value, "must be [low, high] with low < high")
    return vals  # type: ignore[return-value]


def positive_interval(key: str, value: Any) -> tuple[float, float]:
    """[low, high] with 0 < low < high."""
    vals = interval(key, value)
    if vals[0] <= 0:
        fail(key, value, "must be [low, high] with 0 < low < high")
    return vals


def nonnegative_interval(key: str, value: Any) -> tuple[float, float]:
    """[low, high] with 0 <= low < high."""
    vals = interval(key, value)
    if vals[0] < 0:
        fail(key, value, "must be [low, high] with 0 <= low < high")
    return vals


def unit_interval_pair(key: str, value: Any) -> tuple[float, float]:
    """[low, high] with 0 <= low < high <= 1."""
    vals = interval(key, value)
    if not (0.0 <= vals[0] and vals[1] <= 1.0):
        fail(key, value, "must be [low, high] with 0 <= low < high <= 1")
    return vals


def connection_template(key: str, value: Any) -> tuple[tuple[str, str, str], ...]:
    """A list of [to, from, weight] triples."""
    if not isinstance(value, (list, tuple)):
        fail(key, value, "must be a list of [to, from, weight] triples")
    out = []
    for item in value:
        ok = isinstance(item, (list, tuple)) and len(item) == 3
        if not ok or item[0] not in NEURONS or item[1] not in NEURONS or item[2] not in WEIGHT_NAMES:
            fail(key, item, f"each entry is [to, from, weight] with neurons in {', '.join(NEURONS)} "
                             f"and weight in {', '.join(WEIGHT_NAMES)}")
        out.append(tuple(item))
    return tuple(out)



def slopes_list(key: str, value: Any) -> tuple[float, ...]:
    """A list of slopes, each in (-45, 45) degrees."""
    vals = floats_list(key, value)
    for v in vals:
        slope_degrees(key, v)
    return vals


def pushes_list(key: str, value: Any) -> tuple[tuple[float, float], ...]:
    """A list of [impulse, time] pairs: a finite impulse (N s; 0: no push) and a time > 0 (s)."""
    if not isinstance(value, (list, tuple)):
        fail(key, value, "must be a list of [impulse, time] pairs")
    out = []
    for v in value:
        pair = floats_list(key, v) if isinstance(v, (list, tuple)) else ()
        if len(pair) != 2 or not pair[1] > 0:
            fail(key, value, "must be a list of [impulse, time] pairs, the impulse finite (N s) and the time > 0 (s)")
        out.append(pair)
    return tuple(out)


def descriptor_names(key: str, value: Any) -> tuple[str, ...]:
    """1 to 3 distinct names of gait descriptors (cpgwalk.core.step.DESCRIPTORS)."""
    from ..spec.descriptors import DESCRIPTORS
    if not isinstance(value, (list, tuple)) or not 1 <= len(value) <= 3 or len(set(value)) != len(value) \
            or any(v not in DESCRIPTORS for v in value):
        fail(key, value, f"must be 1 to 3 distinct names of {', '.join(DESCRIPTORS)}")
    return tuple(value)


def intervals(key: str, value: Any) -> tuple[tuple[float, float], ...]:
    """A list of [low, high] pairs, low < high."""
    if not isinstance(value, (list, tuple)):
        fail(key, value, "must be a list of [low, high] pairs")
    return tuple(interval(key, v) for v in value)


def whole_numbers(low: int) -> Check:
    """A list of whole numbers >= low."""
    one = whole(low)

    def check(key: str, value: Any) -> tuple[int, ...]:
        if not isinstance(value, (list, tuple)):
            fail(key, value, f"must be a list of whole numbers >= {low}")
        return tuple(one(key, v) for v in value)
    return check


def optional_range(check: Check) -> Check:
    """[] (not varied) or [low, high] with low <= high, each end passing `check`."""
    def range_check(key: str, value: Any) -> tuple[float, ...]:
        if isinstance(value, (list, tuple)) and len(value) == 0:
            return ()
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            fail(key, value, "must be [] (not varied) or [low, high]")
        vals = (check(key, value[0]), check(key, value[1]))
        if not vals[0] <= vals[1]:
            fail(key, value, "must be [low, high] with low <= high")
        return vals
    return range_check


def studied_step(key: str, value: Any) -> float:
    """A time step > 0 and at most VARY_DT_MAX s."""
    value = positive(key, value)
    if value > VARY_DT_MAX * (1 + 1e-12):
        fail(key, value, f"must be at most {VARY_DT_MAX:g} s, the coarsest step the time-step study supports "
                          "(docs/model.md, The time step)")
    return value


def plain(v: Any) -> Any:
    """A value with its tuples as lists (as TOML and messages write it)."""
    if isinstance(v, tuple):
        return [plain(x) for x in v]
    return v
