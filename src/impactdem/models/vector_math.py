"""Branch-free natural logarithm and exponential for loops that LLVM should vectorise
(docs/theory.md §6.1).

numba turns ``math.log`` / ``math.exp`` into calls of the C library, which stop LLVM from
vectorising the loop around them (numba's vector path, SVML, is not available with the pip
llvmlite; docs/performance.md "Step cost after fusion"). These are fdlibm's algorithms
(``__ieee754_log``, ``__ieee754_exp``, Sun Microsystems 1993: a rational/minimax polynomial in a
reduced argument, error below 1 ulp) with the range reduction written as selects instead of bit
manipulation, which limits the argument range:

* :func:`log_near1` for x in [√2/4, 2√2] (the reduction x = 2^k (1 + f), k in {-1, 0, 1});
* :func:`exp_small` for r in [-1.5 ln 2, 1.5 ln 2] = [ln(√2/4), ln(2√2)] (r = k ln 2 + x,
  k in {-1, 0, 1}), so the exponential of any logarithm :func:`log_near1` returns, and of any
  convex combination of such logarithms, is in range.

:func:`log_in_range` says whether x is in the logarithm's range; a caller falls back to
``math.log`` outside it. tests/test_vector_math.py measures the error against ``math.log`` /
``math.exp`` over the whole ranges: at most 1 ulp (measured: see the test's docstring).

The helpers are ``inline="always"``: numba inlines them into the caller's IR, so they are
compiled with the caller's fastmath flags. The error bound holds without ``reassoc`` and ``arcp``
(the fdlibm evaluation order matters); ``contract`` (fused multiply-add) is safe.
"""

from __future__ import annotations

from numba import njit

SQRT_HALF = 0.7071067811865476
SQRT2 = 1.4142135623730951
LOG_LO = 0.35355339059327373  # √2/4
LOG_HI = 2.8284271247461903  # 2√2
LN2_HI = 6.93147180369123816490e-01
LN2_LO = 1.90821492927058770002e-10
HALF_LN2 = 0.34657359027997264

_LG1 = 6.666666666666735130e-01
_LG2 = 3.999999999940941908e-01
_LG3 = 2.857142874366239149e-01
_LG4 = 2.222219843214978396e-01
_LG5 = 1.818357216161805012e-01
_LG6 = 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01

_P1 = 1.66666666666666019037e-01
_P2 = -2.77777777770155933842e-03
_P3 = 6.61375632143793436117e-05
_P4 = -1.65339022054652515390e-06
_P5 = 4.13813679705723846039e-08


@njit(cache=True, inline="always")
def log_in_range(x):
    """True if :func:`log_near1` is accurate at x (√2/4 <= x <= 2√2); False for NaN."""
    return (x >= LOG_LO) & (x <= LOG_HI)


@njit(cache=True, inline="always")
def log_near1(x):
    """ln x for √2/4 <= x <= 2√2, branch-free (fdlibm ``__ieee754_log``); error <= 1 ulp.

    x = 2^k y with y in [√2/2, √2] by an exact scaling (k in {-1, 0, 1}); ln(1 + f) with
    f = y - 1 (exact, Sterbenz) from s = f / (2 + f) and fdlibm's degree-14 minimax polynomial
    R(s²) (|error| < 2^-58.45 on the reduced interval).
    """
    lo = x < SQRT_HALF
    hi = x > SQRT2
    y = x * 2.0 if lo else (x * 0.5 if hi else x)
    k = -1.0 if lo else (1.0 if hi else 0.0)
    f = y - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
    t2 = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
    r = t2 + t1
    hfsq = 0.5 * f * f
    return k * LN2_HI - ((hfsq - (s * (hfsq + r) + k * LN2_LO)) - f)


@njit(cache=True, inline="always")
def exp_small(r):
    """e^r for |r| <= 1.5 ln 2, branch-free (fdlibm ``__ieee754_exp``); error <= 1 ulp.

    r = k ln 2 + x with k in {-1, 0, 1} and |x| <= ln2 / 2 (ln 2 split in a 32-bit head, so
    k ln2_hi is exact, and a tail); e^x from fdlibm's degree-10 Remez polynomial
    (|error| < 2^-59) in its rational form; 2^k applied as an exact scaling.
    """
    up = r > HALF_LN2
    down = r < -HALF_LN2
    k = 1.0 if up else (-1.0 if down else 0.0)
    hi = r - k * LN2_HI
    lo = k * LN2_LO
    x = hi - lo
    t = x * x
    c = x - t * (_P1 + t * (_P2 + t * (_P3 + t * (_P4 + t * _P5))))
    y = 1.0 - ((lo - (x * c) / (2.0 - c)) - hi)
    return y * 2.0 if up else (y * 0.5 if down else y)
