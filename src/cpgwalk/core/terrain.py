"""The ground profile y = p(x): slope + Fourier series + steps (MODEL.md §3)."""

import math

from numba import njit


@njit(cache=True, inline="always")
def ground_height(x, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height):
    """p(x) in metres at horizontal position x (metres)."""
    y = x * slope_tan
    for k in range(fourier_a.shape[0]):
        arg = 2.0 * math.pi * (k + 1) * x / wavelength
        y += fourier_a[k] * math.cos(arg) + fourier_b[k] * math.sin(arg)
    for j in range(step_x.shape[0]):
        if x >= step_x[j]:
            y += step_height[j]
    return y
