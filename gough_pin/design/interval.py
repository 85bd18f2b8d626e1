r"""A small vectorized interval arithmetic on numpy arrays, rounded outward.

An :class:`Interval` holds arrays ``lo <= hi`` of any (broadcastable) shape: a batch of boxes
is evaluated at once.  Every operation returns an enclosure of the exact range of the real
operation over the operands' intervals: the floating-point result of each endpoint is moved
one ulp outward (:func:`numpy.nextafter`), which covers the correctly rounded IEEE
:math:`+, -, \times, /, \sqrt{}` (error at most half an ulp), and the sine and cosine get an
absolute pad of :data:`TRIG_PAD` (libm is accurate to about one ulp, far below it).

Only what the proven certificate (:mod:`gough_pin.design.proven_bound`) needs: sums,
products, squares, square roots, division by a positive interval, sine and cosine with the
exact extrema of an interval of angles, dot and cross products of interval 3-vectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gough_pin.pose import FloatArray

#: Absolute outward pad of the sine and cosine endpoints.
TRIG_PAD = 1e-15


def _down(x: FloatArray) -> FloatArray:
    return np.nextafter(x, -np.inf)


def _up(x: FloatArray) -> FloatArray:
    return np.nextafter(x, np.inf)


@dataclass(frozen=True)
class Interval:
    """Intervals ``[lo, hi]`` elementwise (arrays of one shape, or broadcastable)."""

    lo: FloatArray
    hi: FloatArray

    #: numpy arrays defer to the interval's reflected operators (``array + interval``).
    __array_ufunc__ = None

    @classmethod
    def point(cls, value: FloatArray | float) -> Interval:
        """A degenerate interval (an exactly known float)."""
        array = np.asarray(value, dtype=float)
        return cls(array, array)

    @property
    def mid(self) -> FloatArray:
        return 0.5 * (self.lo + self.hi)

    @property
    def rad(self) -> FloatArray:
        """A radius ``r`` with ``[lo, hi]`` inside ``[mid - r, mid + r]`` (rounded up)."""
        mid = self.mid
        return _up(np.maximum(_up(self.hi - mid), _up(mid - self.lo)))

    def __getitem__(self, key: object) -> Interval:
        return Interval(self.lo[key], self.hi[key])

    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)

    def __add__(self, other: Interval | float) -> Interval:
        other = _as_interval(other)
        return Interval(_down(self.lo + other.lo), _up(self.hi + other.hi))

    __radd__ = __add__

    def __sub__(self, other: Interval | float) -> Interval:
        other = _as_interval(other)
        return Interval(_down(self.lo - other.hi), _up(self.hi - other.lo))

    def __rsub__(self, other: float) -> Interval:
        return _as_interval(other) - self

    def __mul__(self, other: Interval | float) -> Interval:
        other = _as_interval(other)
        products = np.stack(np.broadcast_arrays(self.lo * other.lo, self.lo * other.hi,
                                                self.hi * other.lo, self.hi * other.hi))
        return Interval(_down(products.min(axis=0)), _up(products.max(axis=0)))

    __rmul__ = __mul__

    def square(self) -> Interval:
        """:math:`x^2` (tighter than ``x * x``: one variable)."""
        low, high = self.lo * self.lo, self.hi * self.hi
        straddles = (self.lo <= 0.0) & (self.hi >= 0.0)
        return Interval(np.where(straddles, 0.0, _down(np.minimum(low, high))),
                        _up(np.maximum(low, high)))

    def sqrt(self) -> Interval:
        """:math:`\\sqrt{x}` of the non-negative part."""
        return Interval(np.maximum(_down(np.sqrt(np.maximum(self.lo, 0.0))), 0.0),
                        _up(np.sqrt(np.maximum(self.hi, 0.0))))

    def divide_positive(self, other: Interval) -> Interval:
        """``self / other`` for ``other.lo > 0``."""
        quotients = np.stack(np.broadcast_arrays(self.lo / other.lo, self.lo / other.hi,
                                                 self.hi / other.lo, self.hi / other.hi))
        return Interval(_down(quotients.min(axis=0)), _up(quotients.max(axis=0)))

    def intersect(self, other: Interval) -> Interval:
        """Both enclose the same quantity: keep what both allow."""
        return Interval(np.maximum(self.lo, other.lo), np.minimum(self.hi, other.hi))


def _as_interval(value: Interval | float | FloatArray) -> Interval:
    return value if isinstance(value, Interval) else Interval.point(value)


def cos(angle: Interval) -> Interval:
    """Exact range of the cosine over each interval (endpoints and the extrema
    :math:`2k\\pi`, :math:`(2k+1)\\pi` inside), padded by :data:`TRIG_PAD`."""
    lo, hi = angle.lo, angle.hi
    at_ends = np.stack([np.cos(lo), np.cos(hi)])
    low, high = at_ends.min(axis=0), at_ends.max(axis=0)
    # an extremum k*pi lies in [lo, hi] when floor(hi / pi) > floor(lo / pi) (k even: +1)
    # the quotients by pi are rounded: test a slightly wider interval (a superset stays valid)
    k_lo = np.ceil(lo / np.pi - 1e-12)
    k_hi = np.floor(hi / np.pi + 1e-12)
    has_max = _contains_parity(k_lo, k_hi, 0)
    has_min = _contains_parity(k_lo, k_hi, 1)
    wide = (hi - lo) >= 2.0 * np.pi
    high = np.where(has_max | wide, 1.0, high + TRIG_PAD)
    low = np.where(has_min | wide, -1.0, low - TRIG_PAD)
    return Interval(np.maximum(low, -1.0), np.minimum(high, 1.0))


def sin(angle: Interval) -> Interval:
    """:math:`\\sin x = \\cos(x - \\pi/2)` (the shift rounded outward)."""
    half_pi = np.pi / 2.0
    return cos(Interval(_down(angle.lo - half_pi), _up(angle.hi - half_pi)))


def _contains_parity(k_lo: FloatArray, k_hi: FloatArray, parity: int) -> np.ndarray:
    """Whether an integer ``k`` with ``k % 2 == parity`` lies in ``[k_lo, k_hi]``."""
    first = k_lo + np.mod(parity - k_lo, 2.0)
    return first <= k_hi


def dot(vector: list[Interval], constant: FloatArray) -> Interval:
    """:math:`\\sum_c v_c k_c` for an interval 3-vector and a float vector ``(..., 3)``."""
    total = vector[0] * constant[..., 0]
    for c in (1, 2):
        total = total + vector[c] * constant[..., c]
    return total


def cross(u: list[Interval], v: list[Interval]) -> list[Interval]:
    """:math:`u \\times v` of interval 3-vectors."""
    return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
