"""fma(a, b, c) = a * b + c rounded once (IEEE 754 fused multiply-add), for the compiled core.

The step's arithmetic is written with explicit fused multiply-adds where a product meets a
sum: one instruction instead of two on CPUs with FMA (x86 since 2013, every ARMv8), and a
more accurate result. Explicit, never left to the compiler's contraction: the compiler fuses
differently in scalar and in vectorised code, while an explicit fma rounds the same way
everywhere, so the scalar and the SIMD kernels keep agreeing bit for bit. (Without FMA in
hardware LLVM calls libm's exact fma instead: the same results, slower.)

Compiled code (CPU or GPU) gets LLVM's llvm.fma; called from plain Python (Numba's CUDA
simulator runs the GPU kernel as Python) it is computed exactly with integers, so the
simulator agrees with the compiled kernels bit for bit too.
"""

import math

from numba import types
from numba.extending import intrinsic, overload


def fma(a: float, b: float, c: float) -> float:
    """a * b + c with a single rounding (float64)."""
    a, b, c = float(a), float(b), float(c)
    if not (math.isfinite(a) and math.isfinite(b)):
        return a * b + c  # inf / nan: the same as the fused result
    if not math.isfinite(c):
        return c  # a finite product (even one beyond float range) leaves it as it is
    num_a, den_a = a.as_integer_ratio()  # denominators are powers of two
    num_b, den_b = b.as_integer_ratio()
    num_c, den_c = c.as_integer_ratio()
    numerator = num_a * num_b * den_c + num_c * den_a * den_b
    if numerator == 0:
        return a * b + c  # an exact zero: its sign as IEEE gives it (-0 only for -0 + -0)
    try:
        return numerator / (den_a * den_b * den_c)  # int / int is correctly rounded
    except OverflowError:
        return math.inf if numerator > 0 else -math.inf


@intrinsic
def _fused_multiply_add(typingctx, a, b, c):
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)  # llvm.fma.f64

    return sig, codegen


@overload(fma, target="generic", inline="always")
def _fma_compiled(a, b, c):
    return lambda a, b, c: _fused_multiply_add(a, b, c)
