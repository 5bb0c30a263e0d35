"""The ground profile y = p(x): slope + Fourier series + steps (docs/model.md §4)."""

import math

from numba import njit

from .fused import fma
from .trig import sincos


@njit(cache=True, inline="always")
def fourier_term(x, k, a_k, b_k, wavelength):
    """Term k (0-based) of the series: a cos(2 pi (k+1) x / lambda) + b sin(...)."""
    sin_arg, cos_arg = sincos(2.0 * math.pi * (k + 1) * x / wavelength)
    return fma(a_k, cos_arg, b_k * sin_arg)


@njit(cache=True, inline="always")
def ground_height(x, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height):
    """p(x) in metres at horizontal position x (metres)."""
    y = x * slope_tan
    for k in range(fourier_a.shape[0]):
        y += fourier_term(x, k, fourier_a[k], fourier_b[k], wavelength)
    for j in range(step_x.shape[0]):
        y += step_height[j] if x >= step_x[j] else 0.0
    return y
