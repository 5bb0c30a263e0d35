"""sin and cos together, in straight-line arithmetic the compiler can vectorise.

libm's sin/cos are opaque calls: a loop over a population's lanes that calls them cannot
be turned into SIMD code. This is the fdlibm algorithm (Cody-Waite reduction by pi/2 in
three parts, then the minimax kernels on [-pi/4, pi/4]) written without branches. Within
2 ulp of libm for |x| < 1e5 (the model's angles stay far below; a state beyond 1e6 ends
the evaluation as diverged). NaN and inf give NaN.
"""

import numpy as np
from numba import njit

from .fused import fma

# fdlibm __kernel_sin / __kernel_cos coefficients
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11
# pi/2 in three parts (33 + 33 + rest bits), so n * part is exact for the n we meet
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_TWO_OVER_PI = 6.36619772367581382433e-01


@njit(cache=True, error_model="numpy")
def sincos_kernel(r):
    """(sin r, cos r) for |r| <= pi/4 (the kernels alone, no reduction)."""
    z = r * r
    sin_poly = fma(z, fma(z, fma(z, fma(z, fma(z, _S6, _S5), _S4), _S3), _S2), _S1)
    sin_r = fma(z * r, sin_poly, r)
    half_z = 0.5 * z
    w = 1.0 - half_z
    cos_poly = fma(z, fma(z, fma(z, fma(z, fma(z, _C6, _C5), _C4), _C3), _C2), _C1)
    cos_r = w + fma(z * z, cos_poly, (1.0 - w) - half_z)
    return sin_r, cos_r


@njit(cache=True, error_model="numpy")
def sincos(x):
    """(sin x, cos x) for x in radians."""
    n = np.floor(fma(x, _TWO_OVER_PI, 0.5))  # float floor: no conversion to int (inf stays inf)
    r = fma(-n, _PIO2_3, fma(-n, _PIO2_2, fma(-n, _PIO2_1, x)))
    sin_r, cos_r = sincos_kernel(r)
    quadrant = fma(-4.0, np.floor(n * 0.25), n)
    odd = quadrant == 1.0 or quadrant == 3.0
    sin_x = cos_r if odd else sin_r
    cos_x = sin_r if odd else cos_r
    if quadrant >= 2.0:
        sin_x = -sin_x
    if quadrant == 1.0 or quadrant == 2.0:
        cos_x = -cos_x
    return sin_x, cos_x
