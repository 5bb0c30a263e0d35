"""The ground profile y = p(x): slope + Fourier series + steps + ramps (docs/model.md §4)."""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .fused import fma
from .trig import sincos


class Ground(NamedTuple):
    """The terrain's terms as every kernel takes them, one record (a tuple of arrays to Numba): a new
    term is a field here, its arithmetic in `ground_height` (and `lanestages._stage_ground`), its
    values in config's `Terrain` and `evaluation.pack._ground`; the kernels pass it on unchanged.
    The slope and the wavelength are constants of the model vector (`layout.M_SLOPE_TAN`, `M_WAVELENGTH`)."""

    fourier_a: np.ndarray  # (K,) m, cosine coefficients of the series' harmonics 1..K
    fourier_b: np.ndarray  # (K,) m, sine coefficients
    step_x: np.ndarray  # (J,) m, where each step rises
    step_height: np.ndarray  # (J,) m, its rise
    ramp_x: np.ndarray  # (R,) m, where the slope changes (increasing)
    ramp_grade: np.ndarray  # (R,) the change of the gradient dp/dx there: tan(slope beyond) - tan(slope before)


@njit(cache=True, inline="always")
def fourier_term(x, k, a_k, b_k, wavelength):
    """Term k (0-based) of the series: a cos(2 pi (k+1) x / lambda) + b sin(...)."""
    sin_arg, cos_arg = sincos(2.0 * math.pi * (k + 1) * x / wavelength)
    return fma(a_k, cos_arg, b_k * sin_arg)


@njit(cache=True, inline="always")
def ground_height(x, slope_tan, wavelength, ground):
    """p(x) in metres at horizontal position x (metres); ground: a `Ground`."""
    fourier_a, fourier_b, step_x, step_height, ramp_x, ramp_grade = ground
    y = x * slope_tan
    for k in range(fourier_a.shape[0]):
        y += fourier_term(x, k, fourier_a[k], fourier_b[k], wavelength)
    for j in range(step_x.shape[0]):
        y += step_height[j] if x >= step_x[j] else 0.0
    for j in range(ramp_x.shape[0]):
        y += (x - ramp_x[j]) * ramp_grade[j] if x >= ramp_x[j] else 0.0
    return y


@njit(cache=True)
def ground_heights(xs, slope_tan, wavelength, ground):
    """p(x) in metres at each of the positions xs (metres, a 1-D array): `ground_height` element by element,
    for the hosts (plots, the analysis, the start height) that need the kernels' own profile."""
    out = np.empty(xs.shape[0])
    for i in range(xs.shape[0]):
        out[i] = ground_height(xs[i], slope_tan, wavelength, ground)
    return out
