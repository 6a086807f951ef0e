"""sin, cos, asin and log as straight-line arithmetic, so the frame loops vectorise.

The C library's ``sin``/``cos``/``asin``/``log`` are calls that stop the
compiler vectorising a loop across configurations (numba links no vector math
library). These functions are branch-free polynomials (selects, no jumps): a
vector lane computes exactly the bits a scalar call computes, so a
configuration gives the same result in any lane of any block. Error within
about 2 ulp of the correctly rounded value over the arguments the kernels see
(tests/test_trig.py measures it).

sin, cos: x = q pi/2 + r, q = round(2x/pi), r by Cody-Waite with pi/2 in
three parts (the first two of 33 bits, so q times them is exact for
|q| < 2^20: |x| below about 1.6e6 rad), |r| <= pi/4; then the Taylor series
sin r = r - r^3/3! + ... + r^17/17!, cos r = 1 - r^2/2! + ... + r^16/16!
(first term left out below 1e-18 of the result), the rounding error of
1 - r^2/2 added back; q mod 4 picks function and sign.

asin, |x| <= 1: z = x for |x| <= 1/2, else z = sqrt((1 - |x|)/2) and
asin x = sign(x) (pi/2 - 2 asin z); asin z = z + sum_n c_n z^(2n+1),
c_n = (2n)! / (4^n (n!)^2 (2n + 1)), n = 1 .. 26 (term 27 below 1e-18 z).

log, 0 < u < 1 (the uniform samples of the noise): u = m 2^e with m in
[sqrt(1/2), sqrt(2)) by exact scalings by powers of 2 (selects), then
log m = 2 atanh(s) = 2 (s + s^3/3 + ... + s^23/23), s = (m - 1)/(m + 1),
|s| <= 0.172, and log u = e ln 2 + log m (ln 2 in two parts).
"""

from __future__ import annotations

import math
from fractions import Fraction

import cueing.jit  # noqa: F401  (first: numba's vector width, see there)
import numba as nb
import numpy as np

LANE = dict(cache=True, error_model="numpy", inline="always")

# pi to 60 digits and ln 2 to 40 (facts); the coefficients are exact rationals rounded once
_PI = Fraction("3.14159265358979323846264338327950288419716939937510582097494")
_LN2 = Fraction("0.6931471805599452862267639829951804131269")


def _round_bits(x: Fraction, bits: int) -> float:
    """``x`` rounded to ``bits`` significant bits."""
    e = math.floor(math.log2(abs(x)))
    scale = Fraction(2) ** (e - bits + 1)
    return float(round(x / scale) * scale)


PIO2 = float(_PI / 2)
PIO2_1 = _round_bits(_PI / 2, 33)
PIO2_2 = _round_bits(_PI / 2 - Fraction(PIO2_1), 33)
PIO2_3 = float(_PI / 2 - Fraction(PIO2_1) - Fraction(PIO2_2))
TWO_OVER_PI = float(2 / _PI)
LN2_HI = _round_bits(_LN2, 32)  # times an exponent below 2^20: exact
LN2_LO = float(_LN2 - Fraction(LN2_HI))
SQRT_HALF = math.sqrt(0.5)

S3, S5, S7, S9, S11, S13, S15, S17 = (float(Fraction((-1) ** n, math.factorial(2 * n + 1))) for n in range(1, 9))
C4, C6, C8, C10, C12, C14, C16 = (float(Fraction((-1) ** n, math.factorial(2 * n))) for n in range(2, 9))
(A1, A2, A3, A4, A5, A6, A7, A8, A9, A10, A11, A12, A13, A14, A15, A16, A17, A18, A19, A20, A21, A22, A23, A24,
 A25, A26) = (float(Fraction(math.factorial(2 * n), 4 ** n * math.factorial(n) ** 2 * (2 * n + 1)))
             for n in range(1, 27))
L3, L5, L7, L9, L11, L13, L15, L17, L19, L21, L23 = (float(Fraction(1, 2 * n + 1)) for n in range(1, 12))


@nb.njit(**LANE)
def sin_cos(x):
    """(sin x, cos x), x in radians, |x| < 1.6e6."""
    q = np.floor(x * TWO_OVER_PI + 0.5)
    r = ((x - q * PIO2_1) - q * PIO2_2) - q * PIO2_3
    quadrant = q - 4.0 * np.floor(q * 0.25)
    r2 = r * r
    s = r + r * r2 * (S3 + r2 * (S5 + r2 * (S7 + r2 * (S9 + r2 * (S11 + r2 * (S13 + r2 * (S15 + r2 * S17)))))))
    half = 0.5 * r2
    one_less = 1.0 - half  # its rounding error, (1 - one_less) - half, is exact and added back
    c = one_less + (((1.0 - one_less) - half)
                    + r2 * r2 * (C4 + r2 * (C6 + r2 * (C8 + r2 * (C10 + r2 * (C12 + r2 * (C14 + r2 * C16)))))))
    sin_x = s if quadrant == 0.0 else (c if quadrant == 1.0 else (-s if quadrant == 2.0 else -c))
    cos_x = c if quadrant == 0.0 else (-s if quadrant == 1.0 else (-c if quadrant == 2.0 else s))
    return sin_x, cos_x


@nb.njit(**LANE)
def sin(x):
    """sin x, x in radians."""
    return sin_cos(x)[0]


@nb.njit(**LANE)
def cos(x):
    """cos x, x in radians."""
    return sin_cos(x)[1]


@nb.njit(**LANE)
def asin(x):
    """asin x in radians, |x| <= 1 (NaN outside)."""
    ax = abs(x)
    big = ax > 0.5
    z = math.sqrt((1.0 - ax) * 0.5) if big else x
    z2 = z * z
    p = (A1 + z2 * (A2 + z2 * (A3 + z2 * (A4 + z2 * (A5 + z2 * (A6 + z2 * (A7 + z2 * (A8 + z2 * (A9 + z2 * (
        A10 + z2 * (A11 + z2 * (A12 + z2 * (A13 + z2 * (A14 + z2 * (A15 + z2 * (A16 + z2 * (A17 + z2 * (
            A18 + z2 * (A19 + z2 * (A20 + z2 * (A21 + z2 * (A22 + z2 * (A23 + z2 * (A24 + z2 * (
                A25 + z2 * A26)))))))))))))))))))))))))
    a = z + z * z2 * p
    return math.copysign(PIO2 - 2.0 * a, x) if big else a


@nb.njit(**LANE)
def log_unit(u):
    """Natural log of ``u`` in [2^-63, 1]."""
    e = 0.0
    e = e - 32.0 if u < 2.0 ** -32 else e
    u = u * 2.0 ** 32 if u < 2.0 ** -32 else u
    e = e - 16.0 if u < 2.0 ** -16 else e
    u = u * 2.0 ** 16 if u < 2.0 ** -16 else u
    e = e - 8.0 if u < 2.0 ** -8 else e
    u = u * 2.0 ** 8 if u < 2.0 ** -8 else u
    e = e - 4.0 if u < 2.0 ** -4 else e
    u = u * 2.0 ** 4 if u < 2.0 ** -4 else u
    e = e - 2.0 if u < 2.0 ** -2 else e
    u = u * 2.0 ** 2 if u < 2.0 ** -2 else u
    e = e - 1.0 if u < SQRT_HALF else e
    u = u * 2.0 if u < SQRT_HALF else u
    e = e - 1.0 if u < SQRT_HALF else e
    u = u * 2.0 if u < SQRT_HALF else u
    s = (u - 1.0) / (u + 1.0)
    s2 = s * s
    p = s2 * (L3 + s2 * (L5 + s2 * (L7 + s2 * (L9 + s2 * (L11 + s2 * (L13 + s2 * (L15 + s2 * (
        L17 + s2 * (L19 + s2 * (L21 + s2 * L23))))))))))
    return e * LN2_HI + (e * LN2_LO + (2.0 * s + 2.0 * s * p))
