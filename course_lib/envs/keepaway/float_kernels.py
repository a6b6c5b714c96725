"""CPython's float arithmetic in compiled code, bit for bit: what the keepaway kernels need beyond IEEE's + - x / and
sqrt (which numba and CPython share) and libm's functions (which they call alike).

``math.hypot`` is not libm's hypot in CPython (3.8 on) but its own correctly rounded ``vector_norm``, and ``x ** 2``
is libm's ``pow``, not a product; a compiler left to itself would give other doubles in the last bit now and then,
and keepaway's seeded trajectories would part (``tests/test_keepaway_trajectories``).
"""

from __future__ import annotations

import math

from numba import njit

TWO_PI = 2.0 * math.pi
SPLIT = 134217729.0   # 2^27 + 1, Veltkamp's splitting constant


@njit(cache=True, error_model="numpy")
def product_error(x: float, y: float, z: float) -> float:
    """The exact rounding error x y - z of the product z = fl(x y) (Dekker's two-product with Veltkamp splitting,
    the value C's ``fma(x, y, -z)`` gives)."""
    t = SPLIT * x
    xh = t - (t - x)
    xl = x - xh
    t = SPLIT * y
    yh = t - (t - y)
    yl = y - yh
    return ((xh * yh - z) + xh * yl + xl * yh) + xl * yl


@njit(cache=True, error_model="numpy")
def hypot(x: float, y: float) -> float:
    """sqrt(x^2 + y^2) as CPython's ``math.hypot`` computes it (``vector_norm``): scaled by a power of two, squares
    summed without loss (compensated sums of exact products), one square root, then one differential correction
    h += (x^2 + y^2 - h^2) / (2 h): the same double, bit for bit, for finite x and y."""
    x, y = abs(x), abs(y)
    top = x if x > y else y
    if top == 0.0:
        return top
    scale = math.ldexp(1.0, -math.frexp(top)[1])
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (x * scale, y * scale):
        hi = v * v
        total = csum + hi
        frac1 += product_error(v, v, hi)
        frac2 += (csum - total) + hi
        csum = total
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi = -h * h
    total = csum + hi
    frac1 += product_error(-h, h, hi)
    frac2 += (csum - total) + hi
    csum = total
    h += (csum - 1.0 + (frac1 + frac2)) / (2.0 * h)
    return h / scale


@njit(cache=True, error_model="numpy")
def square(x: float, params) -> float:
    """x ** 2 as CPython computes it: libm's pow(x, 2.0), which differs from the rounded product x x in about 1 of
    1000 doubles. ``params[-1]`` must be 2.0: passed at run time, so that the compiler cannot turn pow(x, 2) into
    x x."""
    return math.pow(x, params[-1])


@njit(cache=True, error_model="numpy")
def normalize_angle(a: float) -> float:
    """An angle in radians wrapped to [-pi, pi): (a + pi) mod 2 pi - pi."""
    return (a + math.pi) % TWO_PI - math.pi
