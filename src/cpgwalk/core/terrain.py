"""The ground profile y = p(x): slope + Fourier series + steps (docs/model.md §4)."""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .fused import fma
from .trig import sincos


class Ground(NamedTuple):
    """The terrain's terms as every kernel takes them, one record (a tuple of arrays to Numba): a new
    term is a field here, its arithmetic in `ground_height` (and `lanestages._stage_ground`), its
    values in config's `Terrain` and `evaluation.pack.model_arrays`; the kernels pass it on unchanged.
    The slope and the wavelength are constants of the model vector (`layout.M_SLOPE_TAN`, `M_WAVELENGTH`)."""

    fourier_a: np.ndarray  # (K,) m, cosine coefficients of the series' harmonics 1..K
    fourier_b: np.ndarray  # (K,) m, sine coefficients
    step_x: np.ndarray  # (J,) m, where each step rises
    step_height: np.ndarray  # (J,) m, its rise


@njit(cache=True, inline="always")
def fourier_term(x, k, a_k, b_k, wavelength):
    """Term k (0-based) of the series: a cos(2 pi (k+1) x / lambda) + b sin(...)."""
    sin_arg, cos_arg = sincos(2.0 * math.pi * (k + 1) * x / wavelength)
    return fma(a_k, cos_arg, b_k * sin_arg)


@njit(cache=True, inline="always")
def ground_height(x, slope_tan, wavelength, ground):
    """p(x) in metres at horizontal position x (metres); ground: a `Ground`."""
    fourier_a, fourier_b, step_x, step_height = ground
    y = x * slope_tan
    for k in range(fourier_a.shape[0]):
        y += fourier_term(x, k, fourier_a[k], fourier_b[k], wavelength)
    for j in range(step_x.shape[0]):
        y += step_height[j] if x >= step_x[j] else 0.0
    return y
