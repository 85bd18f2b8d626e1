r"""A proven upper bound of the variance function over the continuous feasible workspace.

The Kiefer-Wolfowitz bound of :mod:`gough_pin.design.continuous_certificate`,
:math:`\mathrm{eff}_D \ge p / \max_{X\in\mathcal X} d(X)`, needs the *maximum* of the
variance function over the feasible set :math:`\mathcal X`; a local search only finds a
lower estimate of it.  Here an interval branch-and-bound proves an upper bound :math:`U \ge
\max_{\mathcal X} d`, so :math:`p/U` is a proven efficiency bound:

* **Outer box.**  Every feasible pose has :math:`\|P + Rb_i - a_i\| \le L_{\max} + l_i`,
  hence :math:`|P - a_i|_\infty \le L_{\max} + l_i + \|b_i\|` for each leg: the intersection
  of these boxes (and of the controller's pose limits) holds every feasible position; the
  angles cover one period, :math:`q_1, q_3 \in [-\pi, \pi]`, :math:`q_2 \in [-\pi/2, \pi/2]`
  (every rotation has such Euler angles, as :func:`gough_pin.pose.euler_from_rotation` gives
  them; the per-leg variance depends on the rotation only, the joint one through the
  Euler-angle noise also on the angles, so it is bounded for poses written this way).
* **Enclosures** (:mod:`gough_pin.design.interval`, rounded outward) over a box of poses:
  the rotation's entries, the leg vectors :math:`d_i = (P - a_i) + Rb_i`, their platform-frame
  images :math:`e_i = R^T d_i = b_i + R^T(P - a_i)` and the lengths
  :math:`\rho_i^2 = \|d_i\|^2 = \|e_i\|^2 = \|P-a_i\|^2 + \|b_i\|^2 + 2(P-a_i)\cdot Rb_i`
  (the three enclosures intersected).
* **Contraction.**  The position sides of a box are shrunk to what the legs' maximal lengths
  allow given its angles (:func:`_contract_positions`); the part cut away holds no feasible
  pose.
* **Discarding.**  A box is dropped when some leg certainly violates its stroke
  (:math:`\rho_i - l_i` outside the reading range, with the stroke margin and the
  feasibility tolerance), its base cone (:math:`d_i\cdot n^a_i/\rho_i < \cos\alpha`) or its
  platform cone (:math:`e_i\cdot n^b_i/\rho_i < \cos\beta`).  The leg-leg clearance is
  ignored: the set bounded is a superset of the feasible set, so the bound stays valid.
* **Variance enclosure.**  :math:`d(X) = g^TQg` with :math:`g` the 42 Jacobian entries
  :math:`g_i = [-d_i, e_i, -\rho_i]`; with :math:`g \in [g_c - r, g_c + r]`,

  .. math::  g^TQg \le g_c^TQg_c + 2\,|Qg_c|^Tr + r^T|Q|r .

  Per-leg information: :math:`Q = \mathrm{diag}_i M_i^{-1}`.  Joint (GLS) information:
  :math:`d = \mathrm{tr}(V^{-1}JM^{-1}J^T)` with the pose's constraint covariance
  :math:`V(X)`; over the box :math:`V^{-1} \preceq W` (:meth:`JointVariance.precision_upper`:
  :math:`V \succeq (1-\eta)V_c` from the structure :math:`V = F\Sigma F^T + D`, the angle
  columns of :math:`F` enclosed by a first-order Taylor form, :func:`_angle_columns_taylor`), so
  :math:`d \le g^TQg` with :math:`Q_{(i,a),(j,b)} = W_{ij}(M^{-1})_{(i,a),(j,b)}`.
* **Taylor forms** (the least of the three bounds is kept): first order,
  :math:`g = g(c) + J(c)\delta + \epsilon` with :math:`\epsilon` bounded from
  second-derivative norms and the linear part of :math:`d` maximized over the box exactly
  (:func:`_taylor_bound`); second order on boxes near closing, :math:`g = g(c) + J\delta +
  \tfrac12H[\delta,\delta] + \epsilon_3` with the convex part of the quadratic model of
  :math:`d` maximized exactly at the box's vertices (:func:`_taylor2_bound`).
* **Branching.**  The boxes with the largest upper bounds are bisected along the side that
  costs their bound most (the widest, positions over the length scale and angles in rad,
  while the bound is infinite); a child keeps the smaller of its
  own and its parent's bound; the feasible centres of the children (full feasibility check)
  raise the best value found.  A box whose bound is below ``best * (1 + tolerance)`` is
  closed.  The result :math:`U` is the largest bound of the closed and open boxes: proven
  whether or not the gap closed before the budget ran out (then it is only looser).

Floating point: the enclosures are rounded outward; the Taylor models' centre values
(:math:`g`, :math:`J`, :math:`H`, :math:`V_c^{-1}`) are computed in double precision, not in
interval arithmetic, and their rounding (about 1e-15 relative, condition of :math:`V_c` checked
below 1e8) is covered by pads instead: every box bound is raised by ``1e-8`` relative plus
``1e-12`` of :math:`|g|^T|Q||g|` (the worst cancellation in the quadratic form), the smallest
eigenvalue of :math:`V_c` lowered by ``1e-9`` relative and :math:`\eta` raised by ``1e-9``.
That part is an argument on rounding errors, not an interval proof.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gough_pin.design import interval as iv
from gough_pin.design.interval import Interval
from gough_pin.kinematics.feasibility import READING_TOLERANCE
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.platform import Platform
from gough_pin.measurement.simulation import PAPER_NOISE, NoiseModel
from gough_pin.pose import FloatArray
from gough_pin.progress import progress_bar

#: The second-order enclosure is tried on boxes whose first-order bounds are within this
#: factor of the closing threshold (elsewhere it costs more than it gains).
SECOND_ORDER_RANGE = 3.0
#: Relative pad on every box bound (rounding of the quadratic form and of the inverses).
BOUND_PAD = 1e-8


@dataclass(frozen=True)
class ProvenBound:
    r"""A proven upper bound of :math:`\max_{\mathcal X} d(X)` and what was found under it.

    Attributes:
        upper_bound: :math:`U`, proven: no feasible pose has a larger variance function.
        best_variance: the largest variance function at a feasible pose found (a lower
            bound of the maximum).
        best_pose: ``(6,)`` that pose.
        gap_closed: ``U <= best_variance * (1 + tolerance)`` (else the budget ran out first:
            ``U`` is still proven, only looser).
        boxes: boxes evaluated.
        seconds: time spent.
        parameters: :math:`p` of the efficiency bound :math:`p / U`.
    """

    upper_bound: float
    best_variance: float
    best_pose: FloatArray
    gap_closed: bool
    boxes: int
    seconds: float
    parameters: int = 42

    @property
    def efficiency_bound(self) -> float:
        """:math:`p / U`: the design's D-efficiency against every design on the workspace
        is at least this (proven)."""
        return self.parameters / self.upper_bound

    def __repr__(self) -> str:
        return (f"ProvenBound(max d <= {self.upper_bound:.6g} (proven), best found "
                f"{self.best_variance:.6g}, {'gap closed' if self.gap_closed else 'budget out'}"
                f", {self.boxes} boxes, {self.seconds:.1f} s)")


def outer_box(geometry: Geometry) -> FloatArray:
    """``(6, 2)`` a box proven to hold every feasible pose (module docstring)."""
    reach = geometry.reading_range[1] + geometry.leg_offsets + np.linalg.norm(
        geometry.platform_anchors, axis=1)
    low = (geometry.base_anchors - reach[:, None]).max(axis=0)
    high = (geometry.base_anchors + reach[:, None]).min(axis=0)
    box = np.array([[low[0], high[0]], [low[1], high[1]], [low[2], high[2]],
                    [-np.pi, np.pi], [-np.pi / 2, np.pi / 2], [-np.pi, np.pi]])
    limits = geometry.home_pose[:, None] + geometry.pose_limits
    box[:, 0] = np.maximum(box[:, 0], limits[:, 0])
    box[:, 1] = np.minimum(box[:, 1], limits[:, 1])
    return box


@dataclass(frozen=True)
class _LegEnclosures:
    """Interval leg quantities over ``n`` boxes, arrays ``(n, 6)`` (leg last)."""

    lo: FloatArray  # (n, 6) the boxes, positions contracted
    hi: FloatArray
    legs: list[Interval]  # d_i, base frame, 3 components
    platform_legs: list[Interval]  # e_i = R^T d_i
    lengths: Interval  # rho_i
    rotated: list[Interval]  # R b_i
    relative: list[Interval]  # P - a_i
    cos_sin: tuple[Interval, ...]  # c1, s1, c2, s2, c3, s3 as (n, 1)
    possible: np.ndarray  # (n,) not certainly infeasible

    def take(self, index: np.ndarray) -> _LegEnclosures:
        """The enclosures of boxes ``index`` only."""
        return _LegEnclosures(
            lo=self.lo[index], hi=self.hi[index], legs=[c[index] for c in self.legs],
            platform_legs=[c[index] for c in self.platform_legs],
            lengths=self.lengths[index], rotated=[c[index] for c in self.rotated],
            relative=[c[index] for c in self.relative],
            cos_sin=tuple(c[index] for c in self.cos_sin), possible=self.possible[index])


def _contract_positions(geometry: Geometry, lo: FloatArray, hi: FloatArray,
                        rotated: list[Interval], reading_max: float, passes: int = 2
                        ) -> tuple[FloatArray, FloatArray, np.ndarray]:
    r"""Shrink the position sides of boxes to what the legs' maximal lengths allow: with
    :math:`t_i = Rb_i - a_i` (enclosed from the angles alone) and
    :math:`\|P + t_i\| \le \rho^{\max}_i = L_{\max} + l_i`, each component obeys
    :math:`|P_c + t_{ic}| \le \sqrt{(\rho^{\max}_i)^2 - \sum_{c' \ne c}\min(P_{c'} +
    t_{ic'})^2}`.  The part cut away holds no feasible pose.  Returns the contracted boxes
    and which became empty."""
    a = geometry.base_anchors
    lo, hi = lo.copy(), hi.copy()
    reach = np.nextafter((reading_max + geometry.leg_offsets) ** 2, np.inf)  # (6,)
    shift = [rotated[c] - a[:, c] for c in range(3)]  # (n, 6) each
    empty = np.zeros(lo.shape[0], dtype=bool)
    for _ in range(passes):
        legs = [Interval(lo[:, c:c + 1], hi[:, c:c + 1]) + shift[c] for c in range(3)]
        squares = [leg.square().lo for leg in legs]
        total = squares[0] + squares[1] + squares[2]
        for c in range(3):
            room = reach - (total - squares[c]) * (1.0 - 1e-12)
            empty |= (room < 0).any(axis=1)
            half = np.nextafter(np.sqrt(np.maximum(room, 0.0)), np.inf)
            new_lo = np.nextafter(-half - shift[c].hi, -np.inf).max(axis=1)
            new_hi = np.nextafter(half - shift[c].lo, np.inf).min(axis=1)
            lo[:, c] = np.maximum(lo[:, c], new_lo)
            hi[:, c] = np.minimum(hi[:, c], new_hi)
        empty |= (lo[:, :3] > hi[:, :3]).any(axis=1)
        hi[:, :3] = np.where(empty[:, None], lo[:, :3], hi[:, :3])
    return lo, hi, empty


def _enclose_legs(geometry: Geometry, lo: FloatArray, hi: FloatArray, stroke_margin: float
                  ) -> _LegEnclosures:
    a, b = geometry.base_anchors, geometry.platform_anchors
    angles = [Interval(lo[:, k:k + 1], hi[:, k:k + 1]) for k in (3, 4, 5)]
    c1, c2, c3 = (iv.cos(q) for q in angles)
    s1, s2, s3 = (iv.sin(q) for q in angles)
    rot = [[c3 * c2, c3 * s2 * s1 - s3 * c1, c3 * s2 * c1 + s3 * s1],
           [s3 * c2, s3 * s2 * s1 + c3 * c1, s3 * s2 * c1 - c3 * s1],
           [-s2, c2 * s1, c2 * c1]]
    rotated = [rot[c][0] * b[:, 0] + rot[c][1] * b[:, 1] + rot[c][2] * b[:, 2]
               for c in range(3)]
    low, high = geometry.reading_range
    margin = stroke_margin * (high - low) - READING_TOLERANCE * (high - low)
    lo, hi, empty = _contract_positions(geometry, lo, hi, rotated, high - margin)
    relative = [Interval(lo[:, c:c + 1] - a[:, c], hi[:, c:c + 1] - a[:, c]) for c in range(3)]
    relative = [Interval(np.nextafter(r.lo, -np.inf), np.nextafter(r.hi, np.inf))
                for r in relative]
    legs = [relative[c] + rotated[c] for c in range(3)]
    platform_legs = [b[:, c] + (rot[0][c] * relative[0] + rot[1][c] * relative[1]
                                + rot[2][c] * relative[2]) for c in range(3)]
    squared = legs[0].square() + legs[1].square() + legs[2].square()
    squared = squared.intersect(platform_legs[0].square() + platform_legs[1].square()
                                + platform_legs[2].square())
    direct = (relative[0].square() + relative[1].square() + relative[2].square()
              + np.einsum("kc,kc->k", b, b)) + 2.0 * (
        relative[0] * rotated[0] + relative[1] * rotated[1] + relative[2] * rotated[2])
    squared = squared.intersect(direct)
    lengths = squared.sqrt()
    readings = lengths - geometry.leg_offsets
    possible = ~empty[:, None] & (squared.lo <= squared.hi) & (readings.hi >= low + margin) & (
        readings.lo <= high - margin)
    base_axes, platform_axes = geometry.neutral_axes()
    base_limit, platform_limit = geometry.joint_limits_rad
    positive = Interval(np.maximum(lengths.lo, 1e-300), np.maximum(lengths.hi, 1e-300))
    if base_limit < np.pi:
        base_cos = iv.dot(legs, base_axes).divide_positive(positive)
        possible &= base_cos.hi >= np.cos(base_limit) - 1e-12
    if platform_limit < np.pi:
        platform_cos = iv.dot(platform_legs, platform_axes).divide_positive(positive)
        possible &= platform_cos.hi >= np.cos(platform_limit) - 1e-12
    return _LegEnclosures(lo=lo, hi=hi, legs=legs, platform_legs=platform_legs, lengths=lengths,
                          rotated=rotated, relative=relative,
                          cos_sin=(c1, s1, c2, s2, c3, s3), possible=possible.all(axis=1))


def _rows(enclosures: _LegEnclosures) -> Interval:
    """The Jacobian entries :math:`g_i = [-d_i, e_i, -\\rho_i]` as intervals ``(n, 6, 7)``."""
    parts = [-c for c in enclosures.legs] + enclosures.platform_legs + [-enclosures.lengths]
    return Interval(np.stack([p.lo for p in parts], axis=2),
                    np.stack([p.hi for p in parts], axis=2))


def _quadratic_bound(centre: FloatArray, radius: FloatArray, q: FloatArray) -> FloatArray:
    """Upper bound of :math:`g^TQg` over :math:`|g - g_c| \\le r`, rows ``(n, m)``,
    ``q (m, m)`` or ``(n, m, m)`` (module docstring), padded for rounding."""
    c, r = centre[..., None], radius[..., None]
    qc = q @ c
    absolute = np.abs(q)
    value = (c * qc).sum(axis=(1, 2))
    spread = (r * (absolute @ r)).sum(axis=(1, 2))
    magnitude = (np.abs(c) * (absolute @ np.abs(c))).sum(axis=(1, 2))
    bound = value + 2.0 * (np.abs(qc) * r).sum(axis=(1, 2)) + spread
    return bound * (1.0 + BOUND_PAD) + 1e-12 * magnitude


def _rotation_and_derivatives(angles: FloatArray) -> tuple[FloatArray, FloatArray]:
    r""":math:`R` ``(n, 3, 3)`` and :math:`\partial R/\partial q_k` ``(n, 3, 3, 3)`` (k first
    after n): :math:`R[e_x]_\times`, :math:`R_zR_y[e_y]_\times R_x`, :math:`[e_z]_\times R`."""
    c, s = np.cos(angles), np.sin(angles)
    n = angles.shape[0]

    def axis_rotation(k: int) -> FloatArray:
        m = np.zeros((n, 3, 3))
        i, j = [(1, 2), (2, 0), (0, 1)][k]
        m[:, k, k] = 1.0
        m[:, i, i] = m[:, j, j] = c[:, k]
        m[:, i, j], m[:, j, i] = -s[:, k], s[:, k]
        return m

    rx, ry, rz = axis_rotation(0), axis_rotation(1), axis_rotation(2)
    hat = np.zeros((3, 3, 3))
    for k, (i, j) in enumerate([(1, 2), (2, 0), (0, 1)]):
        hat[k, j, i], hat[k, i, j] = 1.0, -1.0
    rot = rz @ ry @ rx
    derivatives = np.stack([rot @ hat[0], rz @ ry @ hat[1] @ rx, hat[2] @ rot], axis=1)
    return rot, derivatives


@dataclass(frozen=True)
class _Taylor:
    r"""First-order model of the Jacobian entries over each box, :math:`g(c + \delta) =
    g(c) + J(c)\delta + \epsilon`, with :math:`|\epsilon|` bounded componentwise.

    Attributes: ``rows (n, 6, 7)`` :math:`g(c)`, ``jacobian (n, 6, 7, 6)`` :math:`J(c)`,
    ``remainder (n, 6, 7)`` the bound on :math:`|\epsilon|`, ``radius (n, 6)`` of the box."""

    rows: FloatArray
    jacobian: FloatArray
    remainder: FloatArray
    radius: FloatArray


def _taylor(geometry: Geometry, lo: FloatArray, hi: FloatArray, enclosures: _LegEnclosures
            ) -> _Taylor:
    r"""Second-order remainders from :math:`\|\partial R/\partial q\|,
    \|\partial^2 R/\partial q\partial q\| \le 1` (products of rotations and unit
    generators), with :math:`s_q = \sum_k r_{q_k}` and :math:`s_P = \|r_P\|`:
    :math:`\|\epsilon_d\| \le \tfrac12\|b\|s_q^2`,
    :math:`\|\epsilon_e\| \le s_qs_P + \tfrac12\max\|P - a\|\,s_q^2`,
    :math:`|\epsilon_\rho| \le \tfrac12((s_P + \|b\|s_q)^2/\rho_{\min} + \|b\|s_q^2)`."""
    a, b = geometry.base_anchors, geometry.platform_anchors
    centre = 0.5 * (lo + hi)
    radius = np.nextafter(np.maximum(hi - centre, centre - lo), np.inf)
    rot, d_rot = _rotation_and_derivatives(centre[:, 3:])
    relative = centre[:, None, :3] - a[None]  # (n, 6, 3)
    rotated = np.einsum("nij,kj->nki", rot, b)
    legs = relative + rotated
    platform_legs = np.einsum("nji,nkj->nki", rot, relative) + b[None]
    lengths = np.linalg.norm(legs, axis=2)
    units = legs / lengths[..., None]
    n = centre.shape[0]
    jac = np.zeros((n, 6, 7, 6))
    jac[:, :, 0:3, 0:3] = -np.eye(3)
    jac[:, :, 0:3, 3:6] = -np.einsum("nqij,kj->nkiq", d_rot, b)
    jac[:, :, 3:6, 0:3] = np.broadcast_to(rot.transpose(0, 2, 1)[:, None], (n, 6, 3, 3))
    jac[:, :, 3:6, 3:6] = np.einsum("nqji,nkj->nkiq", d_rot, relative)
    jac[:, :, 6, :] = np.einsum("nki,nkij->nkj", units, jac[:, :, 0:3, :])
    rows = np.concatenate([-legs, platform_legs, -lengths[..., None]], axis=2)
    s_q = radius[:, 3:].sum(axis=1)[:, None]  # (n, 1)
    s_p = np.sqrt((radius[:, :3] ** 2).sum(axis=1))[:, None]
    b_norm = np.linalg.norm(b, axis=1)[None]  # (1, 6)
    far = np.sqrt(sum(np.maximum(np.abs(r.lo), np.abs(r.hi)) ** 2
                      for r in enclosures.relative))  # (n, 6)
    rho_min = enclosures.lengths.lo
    eps_d = 0.5 * b_norm * s_q**2
    eps_e = s_q * s_p + 0.5 * far * s_q**2
    with np.errstate(divide="ignore"):
        eps_rho = 0.5 * ((s_p + b_norm * s_q) ** 2 / rho_min + b_norm * s_q**2)
    eps_rho = np.where(rho_min > 0, eps_rho, np.inf)
    remainder = np.concatenate([np.repeat(eps_d[..., None], 3, axis=2),
                                np.repeat(eps_e[..., None], 3, axis=2), eps_rho[..., None]],
                               axis=2) * (1.0 + 1e-12)
    return _Taylor(rows=rows, jacobian=jac, remainder=remainder, radius=radius)


def _taylor_bound(model: _Taylor, q: FloatArray) -> FloatArray:
    r"""Upper bound of :math:`g^TQg` over the box from the model :math:`g = g_c + J\delta +
    \epsilon` (``q (42, 42)`` or ``(n, 42, 42)``, positive semidefinite):

    .. math::  g_c^TQg_c + \sum_j |2J^TQg_c|_j r_j + 2|Qg_c|^T|\epsilon|
               + \left(\sqrt{r^T|J^TQJ|r} + \sqrt{|\epsilon|^T|Q||\epsilon|}\right)^2

    (the linear term's maximum over the box exactly; the rest by the triangle inequality in
    the :math:`Q`-norm)."""
    n = model.rows.shape[0]
    g = model.rows.reshape(n, 42, 1)
    jac = model.jacobian.reshape(n, 42, 6)
    eps = model.remainder.reshape(n, 42, 1)
    r = model.radius
    qg = q @ g  # (n, 42, 1)
    value = (g * qg).sum(axis=(1, 2))
    linear = np.abs(2.0 * (jac.transpose(0, 2, 1) @ qg))[..., 0]  # (n, 6)
    curvature = np.abs(jac.transpose(0, 2, 1) @ (q @ jac))  # (n, 6, 6)
    absolute = np.abs(q)
    with np.errstate(invalid="ignore"):  # an infinite remainder gives an infinite bound
        second = np.sqrt((r * (curvature @ r[..., None])[..., 0]).sum(axis=1)) + np.sqrt(
            (eps * (absolute @ eps)).sum(axis=(1, 2)))
    # 2 (Qg).eps by blocks: Euclidean norms of (Qg) on d_i, e_i against the norm bounds
    blocks = qg.reshape(n, 6, 7)
    eps_blocks = model.remainder  # (n, 6, 7): components 0-2 equal, 3-5 equal
    cross = 2.0 * (np.linalg.norm(blocks[:, :, 0:3], axis=2) * eps_blocks[:, :, 0]
                   + np.linalg.norm(blocks[:, :, 3:6], axis=2) * eps_blocks[:, :, 3]
                   + np.abs(blocks[:, :, 6]) * eps_blocks[:, :, 6]).sum(axis=1)
    spread = (curvature @ r[..., None])[..., 0] * r
    bound = value + (linear * r).sum(axis=1) + cross + second**2
    magnitude = (np.abs(g) * (absolute @ np.abs(g))).sum(axis=(1, 2))
    # what each coordinate's half-width costs (to choose the side to bisect): the linear and
    # curvature terms by coordinate, the remainder terms shared by the half-widths
    rest = bound - value - (linear * r).sum(axis=1) - spread.sum(axis=1)
    score = linear * r + spread + rest[:, None] * r / np.maximum(r.sum(axis=1), 1e-300)[:, None]
    return bound * (1.0 + BOUND_PAD) + 1e-12 * magnitude, score


_SIGNS = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6, indexing="ij")).reshape(6, -1).T  # (64, 6)


@dataclass(frozen=True)
class _Taylor2:
    r"""Second-order model :math:`g(c + \delta) = g(c) + J\delta + \tfrac12 H[\delta, \delta]
    + \epsilon_3` over each box: ``rows (n, 42)``, ``jacobian (n, 42, 6)``,
    ``hessian (n, 42, 6, 6)``, ``remainder (n, 42)`` (bound on :math:`|\epsilon_3|`),
    ``radius (n, 6)``."""

    rows: FloatArray
    jacobian: FloatArray
    hessian: FloatArray
    remainder: FloatArray
    radius: FloatArray


def _rotation_factors(angles: FloatArray) -> list[list[FloatArray]]:
    """``[R_x, R_y, R_z]``, each with its first and second derivatives ``(n, 3, 3)``."""
    c, s = np.cos(angles), np.sin(angles)
    n = angles.shape[0]
    factors = []
    for k, (i, j) in enumerate([(1, 2), (2, 0), (0, 1)]):
        m = np.zeros((n, 3, 3))
        m[:, k, k] = 1.0
        m[:, i, i] = m[:, j, j] = c[:, k]
        m[:, i, j], m[:, j, i] = -s[:, k], s[:, k]
        hat = np.zeros((3, 3))
        hat[j, i], hat[i, j] = 1.0, -1.0
        factors.append([m, m @ hat, m @ hat @ hat])
    return factors


def _taylor2(geometry: Geometry, lo: FloatArray, hi: FloatArray, enclosures: _LegEnclosures
             ) -> _Taylor2:
    r"""Third-order remainders from :math:`\|\partial^kR\| \le 1` (:math:`k \le 3`), with
    :math:`s_q = \sum_k r_{q_k}`, :math:`s_P = \|r_P\|`, :math:`A_1 = s_P + \|b\|s_q`,
    :math:`A_2 = \|b\|s_q^2`: :math:`|\epsilon_d| \le \|b\|s_q^3/6`,
    :math:`|\epsilon_e| \le (3s_q^2s_P + \max\|P - a\|\,s_q^3)/6` and, from
    :math:`\rho\rho''' = 3d'\cdot d'' + d\cdot d''' - 3\rho'\rho''` along a segment,
    :math:`|\epsilon_\rho| \le (6A_1A_2/\rho_{\min} + \|b\|s_q^3 + 3A_1^3/\rho_{\min}^2)/6`."""
    a, b = geometry.base_anchors, geometry.platform_anchors
    centre = 0.5 * (lo + hi)
    radius = np.nextafter(np.maximum(hi - centre, centre - lo), np.inf)
    n = centre.shape[0]
    (rx, rx1, rx2), (ry, ry1, ry2), (rz, rz1, rz2) = _rotation_factors(centre[:, 3:])
    orders = {0: (rx, rx1, rx2), 1: (ry, ry1, ry2), 2: (rz, rz1, rz2)}

    def derivative(counts: tuple[int, int, int]) -> FloatArray:
        return orders[2][counts[2]] @ orders[1][counts[1]] @ orders[0][counts[0]]

    rot = derivative((0, 0, 0))
    first = [derivative(tuple(int(k == m) for m in range(3))) for k in range(3)]
    second = [[derivative(tuple((j == m) + (k == m) for m in range(3))) for k in range(3)]
              for j in range(3)]
    relative = centre[:, None, :3] - a[None]  # (n, 6, 3)
    legs = relative + np.einsum("nij,kj->nki", rot, b)
    platform_legs = np.einsum("nji,nkj->nki", rot, relative) + b[None]
    lengths = np.linalg.norm(legs, axis=2)
    units = legs / lengths[..., None]
    jac_d = np.zeros((n, 6, 3, 6))
    jac_d[..., 0:3] = np.eye(3)
    hess_d = np.zeros((n, 6, 3, 6, 6))
    jac_e = np.zeros((n, 6, 3, 6))
    jac_e[..., 0:3] = rot.transpose(0, 2, 1)[:, None]
    hess_e = np.zeros((n, 6, 3, 6, 6))
    for k in range(3):
        jac_d[..., 3 + k] = np.einsum("nij,kj->nki", first[k], b)
        jac_e[..., 3 + k] = np.einsum("nji,nkj->nki", first[k], relative)
        cross_term = first[k].transpose(0, 2, 1)[:, None]  # d2e / dP_i dq_k = dR_k^T e_i
        hess_e[..., 0:3, 3 + k] = cross_term
        hess_e[..., 3 + k, 0:3] = cross_term
        for j in range(3):
            hess_d[..., 3 + j, 3 + k] = np.einsum("nij,kj->nki", second[j][k], b)
            hess_e[..., 3 + j, 3 + k] = np.einsum("nji,nkj->nki", second[j][k], relative)
    jac_rho = np.einsum("nki,nkij->nkj", units, jac_d)
    hess_rho = (np.einsum("nkia,nkib->nkab", jac_d, jac_d)
                - np.einsum("nka,nkb->nkab", jac_rho, jac_rho)) / lengths[..., None, None] \
        + np.einsum("nki,nkiab->nkab", units, hess_d)
    rows = np.concatenate([-legs, platform_legs, -lengths[..., None]], axis=2)
    jacobian = np.concatenate([-jac_d, jac_e, -jac_rho[:, :, None]], axis=2)
    hessian = np.concatenate([-hess_d, hess_e, -hess_rho[:, :, None]], axis=2)
    s_q = radius[:, 3:].sum(axis=1)[:, None]
    s_p = np.sqrt((radius[:, :3] ** 2).sum(axis=1))[:, None]
    b_norm = np.linalg.norm(b, axis=1)[None]
    far = np.sqrt(sum(np.maximum(np.abs(r.lo), np.abs(r.hi)) ** 2
                      for r in enclosures.relative))
    rho_min = enclosures.lengths.lo
    a1, a2 = s_p + b_norm * s_q, b_norm * s_q**2
    eps_d = b_norm * s_q**3 / 6.0
    eps_e = (3.0 * s_q**2 * s_p + far * s_q**3) / 6.0
    with np.errstate(divide="ignore", invalid="ignore"):
        eps_rho = (6.0 * a1 * a2 / rho_min + b_norm * s_q**3 + 3.0 * a1**3 / rho_min**2) / 6.0
    eps_rho = np.where(rho_min > 0, eps_rho, np.inf)
    remainder = np.concatenate([np.repeat(eps_d[..., None], 3, axis=2),
                                np.repeat(eps_e[..., None], 3, axis=2), eps_rho[..., None]],
                               axis=2) * (1.0 + 1e-12)
    return _Taylor2(rows=rows.reshape(n, 42), jacobian=jacobian.reshape(n, 42, 6),
                    hessian=hessian.reshape(n, 42, 6, 6), remainder=remainder.reshape(n, 42),
                    radius=radius)


def _taylor2_bound(model: _Taylor2, q: FloatArray) -> FloatArray:
    r"""Upper bound of :math:`g^TQg` over the box from the second-order model
    :math:`g = g_c + J\delta + \tfrac12H[\delta,\delta] + \epsilon_3` (:math:`Q \succeq 0`):
    with :math:`S = J^TQJ + \sum_a (Qg_c)_a H_a` (half the Hessian of :math:`d` at the
    centre) and :math:`S^+` its positive part,

    .. math::  g_c^TQg_c + \max_{\text{vertices } \delta}(2g_c^TQJ\delta + \delta^TS^+\delta)
               + \|J\delta\|_Q\|h\|_Q + \tfrac14\|h\|_Q^2
               + 2(|Qg_c| + |QJ|r + \tfrac12|Q|h)^T|\epsilon_3| + |\epsilon_3|^T|Q||\epsilon_3|

    where :math:`h = |H|[r, r] \ge |H[\delta,\delta]|` and :math:`\|x\|_Q^2 \le
    |x|^T|Q||x|`: the convex quadratic's maximum over a box is at a vertex."""
    g = model.rows[..., None]
    jac, eps, r = model.jacobian, model.remainder[..., None], model.radius
    qg = q @ g  # (n, 42, 1)
    value = (g * qg).sum(axis=(1, 2))
    gradient = 2.0 * (jac.transpose(0, 2, 1) @ qg)[..., 0]  # (n, 6)
    qj = q @ jac
    half_hessian = jac.transpose(0, 2, 1) @ qj + np.einsum("na,naij->nij", qg[..., 0],
                                                             model.hessian)
    half_hessian = 0.5 * (half_hessian + half_hessian.transpose(0, 2, 1))
    values, vectors = np.linalg.eigh(half_hessian)
    positive = np.einsum("nij,nj,nkj->nik", vectors, np.maximum(values, 0.0), vectors)
    steps = _SIGNS[None] * r[:, None, :]  # (n, 64, 6)
    vertex = (steps * gradient[:, None, :]).sum(axis=2) + np.einsum(
        "nvi,nij,nvj->nv", steps, positive, steps)
    # the positive part's rounding: pad by the eigenvalues' scale
    vertex_max = vertex.max(axis=1) + 1e-12 * np.abs(values).max(axis=1) * (r**2).sum(axis=1)
    absolute = np.abs(q)
    h = np.einsum("naij,ni,nj->na", np.abs(model.hessian), r, r)[..., None]  # (n, 42, 1)
    with np.errstate(invalid="ignore"):
        linear_norm = np.sqrt((r * (np.abs(jac.transpose(0, 2, 1) @ qj) @ r[..., None])[..., 0])
                              .sum(axis=1))
        h_norm = np.sqrt((h * (absolute @ h)).sum(axis=(1, 2)))
        reach = np.abs(qg) + np.abs(qj) @ r[..., None] + 0.5 * (absolute @ h)
        tail = 2.0 * (reach * eps).sum(axis=(1, 2)) + (eps * (absolute @ eps)).sum(axis=(1, 2))
    bound = value + vertex_max + linear_norm * h_norm + 0.25 * h_norm**2 + tail
    magnitude = (np.abs(g) * (absolute @ np.abs(g))).sum(axis=(1, 2))
    return bound * (1.0 + BOUND_PAD) + 1e-12 * magnitude


def _angle_columns_taylor(geometry: Geometry, enclosures: _LegEnclosures) -> list[Interval]:
    r"""First-order Taylor enclosures of the angle columns :math:`t_{ik} = ((Rb_i)\times
    (P - a_i))\cdot\omega_k` of the pose-noise gradients (:math:`\omega_k` the columns of
    :math:`E(q)`: :math:`R_zR_ye_x`, :math:`R_ze_y`, :math:`e_z`), ``(n, 6)`` each: the
    gradient at the box centre plus, from :math:`\|(Rb)^{(m)}\| \le \|b\|s_q^m`,
    :math:`\|\omega^{(m)}\| \le s_q^m`, :math:`\|p'\| \le s_P`, :math:`\|p\| \le
    \max\|P - a\|` along a segment, the remainder
    :math:`\tfrac12|t''| \le 2\|b\|s_q(\max\|P - a\|\,s_q + s_P)`.  (The naive interval
    evaluation is about twice as wide.)"""
    a, b = geometry.base_anchors, geometry.platform_anchors
    lo, hi = enclosures.lo, enclosures.hi
    centre = 0.5 * (lo + hi)
    radius = np.nextafter(np.maximum(hi - centre, centre - lo), np.inf)
    (rx, rx1, _), (ry, ry1, _), (rz, rz1, _) = _rotation_factors(centre[:, 3:])
    rot = rz @ ry @ rx
    d_rot = [rz @ ry @ rx1, rz @ ry1 @ rx, rz1 @ ry @ rx]
    e_x, e_y, e_z = np.eye(3)
    n = centre.shape[0]
    omega = [rz @ ry @ e_x, rz @ e_y, np.broadcast_to(e_z, (n, 3))]
    zero = np.zeros((n, 3))
    d_omega = [[zero, rz @ ry1 @ e_x, rz1 @ ry @ e_x], [zero, zero, rz1 @ e_y],
               [zero, zero, zero]]
    relative = centre[:, None, :3] - a[None]  # (n, 6, 3)
    rotated = np.einsum("nij,kj->nki", rot, b)
    moment = np.cross(rotated, relative)  # (n, 6, 3)
    s_q = radius[:, 3:].sum(axis=1)[:, None]
    s_p = np.sqrt((radius[:, :3] ** 2).sum(axis=1))[:, None]
    b_norm = np.linalg.norm(b, axis=1)[None]
    far = np.sqrt(sum(np.maximum(np.abs(r.lo), np.abs(r.hi)) ** 2
                      for r in enclosures.relative))
    remainder = 2.0 * b_norm * s_q * (far * s_q + s_p) * (1.0 + 1e-12)
    columns = []
    for k in range(3):
        value = np.einsum("nki,ni->nk", moment, omega[k])
        spread = np.zeros_like(value)
        by_position = np.cross(omega[k][:, None, :], rotated)  # d t / d P
        for c in range(3):
            spread += np.abs(by_position[:, :, c]) * radius[:, c:c + 1]
        for j in range(3):
            d_rotated = np.einsum("nij,kj->nki", d_rot[j], b)
            slope = np.einsum("nki,ni->nk", np.cross(d_rotated, relative), omega[k]) + \
                np.einsum("nki,ni->nk", moment, d_omega[k][j])
            spread += np.abs(slope) * radius[:, 3 + j:4 + j]
        half = (spread + remainder) * (1.0 + 1e-12) + 1e-15 * np.abs(value)
        columns.append(Interval(value - half, value + half))
    return columns


class PerLegVariance:
    r"""Enclosure of :math:`d(X) = \sum_i g_i^TM_i^{-1}g_i` (block-diagonal information)."""

    parameters = 42

    def __init__(self, geometry: Geometry, inverse_information: FloatArray) -> None:
        self.geometry = geometry
        blocks = np.asarray(inverse_information, dtype=float)
        self.q = np.zeros((42, 42))
        for leg in range(6):
            self.q[7 * leg:7 * leg + 7, 7 * leg:7 * leg + 7] = blocks[leg]

    def upper(self, enclosures: _LegEnclosures, model: _Taylor,
              second_order: Callable[[np.ndarray], _Taylor2], threshold: float = -np.inf
              ) -> tuple[FloatArray, FloatArray]:
        """Bounds ``(n,)`` over the boxes (the least of the three enclosures; the costly
        second-order one, ``second_order(indices)``, only where the others are between
        ``threshold`` and :data:`SECOND_ORDER_RANGE` times it: small boxes that may close)
        and what each side costs ``(n, 6)``."""
        rows = _rows(enclosures)
        n = rows.lo.shape[0]
        taylor, score = _taylor_bound(model, self.q)
        bound = np.fmin(_quadratic_bound(rows.mid.reshape(n, 42), rows.rad.reshape(n, 42),
                                         self.q), taylor)
        again = np.flatnonzero((bound > threshold) & (bound <= SECOND_ORDER_RANGE * threshold))
        if again.size:
            bound[again] = np.fmin(bound[again], _taylor2_bound(second_order(again), self.q))
        return bound, score


class JointVariance:
    r"""Enclosure of :math:`d(X) = \mathrm{tr}(V(X)^{-1}JM^{-1}J^T)` (joint GLS information of
    :mod:`gough_pin.design.joint_information`, constraint covariance of
    :func:`gough_pin.measurement.covariance.pose_covariances`)."""

    parameters = 42

    def __init__(self, geometry: Geometry, inverse_information: FloatArray,
                 noise: NoiseModel = PAPER_NOISE) -> None:
        self.geometry = geometry
        self.inverse = np.asarray(inverse_information, dtype=float)
        self.variances = noise.variances()
        self.floor = (1e-9 * geometry.length_scale_m**2) ** 2

    def precision_upper(self, enclosures: _LegEnclosures) -> FloatArray:
        r""":math:`W \succeq V(X)^{-1}` over each box ``(n, 6, 6)``.
        :math:`V = F\Sigma F^T + D` with :math:`F_i = [d_i^T, ((Rb_i)\times
        d_i)^TE(q)]`, :math:`\Sigma` the pose noise variances and :math:`D` diagonal
        (reading noise, floor).  With :math:`F = F_c + \Delta F`, :math:`|\Delta F| \le
        R_F`, :math:`D \in D_c \pm R_D` over the box, :math:`V_c = F_c\Sigma F_c^T + D_c`,
        :math:`S = V_c^{-1/2}`, :math:`A = SF_c\Sigma^{1/2}` (:math:`\|A\| \le 1`),
        :math:`B = S\Delta F\Sigma^{1/2}`:

        .. math::  SVS = I + AB^T + BA^T + BB^T + S(D - D_c)S \succeq (1 - \eta) I,
                   \quad \eta = \frac{2\|R_F\Sigma^{1/2}\|_F}{\sqrt{\lambda_{\min}(V_c)}}
                   + \frac{\max R_D}{\lambda_{\min}(V_c)},

        so :math:`V^{-1} \preceq W = V_c^{-1}/(1 - \eta)`; where :math:`\eta \ge 0.9` (a
        wide box) :math:`V \succeq D \succeq D_{\min}` gives the cruder
        :math:`W = D_{\min}^{-1}`."""
        e = enclosures
        c1, s1, c2, s2, c3, s3 = e.cos_sin
        w = iv.cross(e.rotated, e.relative)  # (R b) x d = (R b) x (P - a)
        # t = w^T E(q): E columns [c3 c2, s3 c2, -s2], [-s3, c3, 0], [0, 0, 1]
        t = [w[0] * (c3 * c2) + w[1] * (s3 * c2) - w[2] * s2, w[1] * c3 - w[0] * s3, w[2]]
        t = [t[k].intersect(taylor) for k, taylor in enumerate(
            _angle_columns_taylor(self.geometry, e))]
        columns = list(e.legs) + t
        f_centre = np.stack([c.mid for c in columns], axis=2)  # (n, 6, 6)
        f_radius = np.stack([c.rad for c in columns], axis=2)
        sigma = self.variances[:6]
        diagonal = e.lengths.square() * self.variances[6] + self.floor
        centre = np.einsum("nia,a,nja->nij", f_centre, sigma, f_centre)
        index = np.arange(6)
        centre[:, index, index] += diagonal.mid
        values, vectors = np.linalg.eigh(centre)
        smallest = values[:, 0]
        good = smallest > 1e-8 * values[:, -1]
        smallest = np.where(good, smallest * (1.0 - 1e-9), 1.0)
        spread = np.sqrt(np.einsum("nia,a->n", f_radius**2, sigma)) * (1.0 + 1e-12)
        eta = 2.0 * spread / np.sqrt(smallest) + diagonal.rad.max(axis=1) / smallest + 1e-9
        good &= eta < 0.9
        weight = np.einsum("nij,nj,nkj->nik", vectors, 1.0 / np.abs(values), vectors) / (
            1.0 - np.minimum(eta, 0.9))[:, None, None]
        # where the box is too wide: V >= D (the pose part is positive semidefinite), so
        # W = D_min^-1, cruder but finite on every box
        crude = 1.0 / np.maximum(diagonal.lo, self.floor) * (1.0 + 1e-12)
        rows_bad = np.flatnonzero(~good)
        weight[rows_bad] = 0.0
        weight[rows_bad[:, None], index[None, :], index[None, :]] = crude[rows_bad]
        return weight

    def upper(self, enclosures: _LegEnclosures, model: _Taylor,
              second_order: Callable[[np.ndarray], _Taylor2], threshold: float = -np.inf
              ) -> tuple[FloatArray, FloatArray]:
        """As :meth:`PerLegVariance.upper`."""
        rows = _rows(enclosures)
        n = rows.lo.shape[0]
        score = np.full((n, 6), np.nan)
        precision = self.precision_upper(enclosures)
        bad = ~np.isfinite(precision).all(axis=(1, 2))
        bound = np.full(n, np.inf)
        good = np.flatnonzero(~bad)
        if good.size:
            weight = precision[good]
            q = np.repeat(np.repeat(weight, 7, axis=1), 7, axis=2) * self.inverse[None]
            sub = _Taylor(rows=model.rows[good], jacobian=model.jacobian[good],
                          remainder=model.remainder[good], radius=model.radius[good])
            taylor, score[good] = _taylor_bound(sub, q)
            cheap = np.fmin(_quadratic_bound(rows.mid[good].reshape(-1, 42),
                                             rows.rad[good].reshape(-1, 42), q), taylor)
            again = np.flatnonzero((cheap > threshold)
                                   & (cheap <= SECOND_ORDER_RANGE * threshold))
            if again.size:
                cheap[again] = np.fmin(cheap[again], _taylor2_bound(
                    second_order(good[again]), q[again]))
            bound[good] = cheap
        return bound, score


def prove_upper_bound(platform: Platform, variance: PerLegVariance | JointVariance,
                      variance_of, best_variance: float, best_pose: FloatArray,
                      stroke_margin: float = 0.0, tolerance: float = 0.02,
                      time_budget_s: float = 60.0, max_boxes: int = 20_000_000,
                      batch: int = 2048, progress: bool = False, debug: bool = False
                      ) -> ProvenBound:
    """Branch and bound (module docstring) from the best value found so far
    (``best_variance`` at the feasible ``best_pose``, e.g. the local search's);
    ``variance_of(poses (n, 6)) -> (n,)`` evaluates the variance function exactly."""
    geometry = platform.geometry
    start = time.perf_counter()
    scale = np.array([geometry.length_scale_m] * 3 + [1.0] * 3)
    box = outer_box(geometry)
    lo, hi = box[None, :, 0].copy(), box[None, :, 1].copy()
    upper = np.array([np.inf])
    axes = np.array([-1])  # side to bisect next (-1: the widest)
    closed_max = -np.inf
    best, best_at = float(best_variance), np.asarray(best_pose, dtype=float)
    evaluated = 1
    low_read, high_read = geometry.reading_range
    margin = stroke_margin * (high_read - low_read)
    meter = progress_bar(None, "proven bound", unit="boxes", enabled=progress)
    while lo.shape[0]:
        threshold = best * (1.0 + tolerance)
        if upper.max() <= threshold:
            closed_max = max(closed_max, float(upper.max()))
            lo, hi, upper, axes = lo[:0], hi[:0], upper[:0], axes[:0]
            break
        if evaluated >= max_boxes or time.perf_counter() - start > time_budget_s:
            break
        count = min(batch, lo.shape[0])
        pick = np.argpartition(-upper, count - 1)[:count] if count < lo.shape[0] \
            else np.arange(lo.shape[0])
        keep = np.ones(lo.shape[0], dtype=bool)
        keep[pick] = False
        plo, phi, pup, axis = lo[pick], hi[pick], upper[pick], axes[pick]
        lo, hi, upper, axes = lo[keep], hi[keep], upper[keep], axes[keep]
        axis = np.where(axis >= 0, axis, np.argmax((phi - plo) / scale, axis=1))
        mid = 0.5 * (plo[np.arange(count), axis] + phi[np.arange(count), axis])
        left_hi, right_lo = phi.copy(), plo.copy()
        left_hi[np.arange(count), axis] = mid
        right_lo[np.arange(count), axis] = mid
        clo, chi = np.vstack([plo, right_lo]), np.vstack([left_hi, phi])
        parent = np.concatenate([pup, pup])
        enclosures = _enclose_legs(geometry, clo, chi, stroke_margin)
        alive = np.flatnonzero(enclosures.possible)
        evaluated += clo.shape[0]
        if alive.size == 0:
            continue
        sub = enclosures.take(alive)
        sub_lo, sub_hi = sub.lo, sub.hi  # contracted
        model = _taylor(geometry, sub_lo, sub_hi, sub)

        def second_order(index: np.ndarray, lo_: FloatArray = sub_lo, hi_: FloatArray = sub_hi,
                         legs_: _LegEnclosures = sub) -> _Taylor2:
            return _taylor2(geometry, lo_[index], hi_[index], legs_.take(index))

        own, score = variance.upper(sub, model, second_order, best * (1.0 + tolerance))
        child_axes = np.where(np.isfinite(score).all(axis=1) & (own < np.inf),
                              np.argmax(np.nan_to_num(score, nan=-1.0), axis=1), -1)
        child_upper = np.minimum(np.where(np.isnan(own), np.inf, own), parent[alive])
        centres = 0.5 * (sub_lo + sub_hi)
        feasible = platform.is_feasible(centres)
        if feasible.any():
            readings = platform.inverse_kinematics(centres[feasible])
            inside = ((readings >= low_read + margin) & (readings <= high_read - margin)).all(
                axis=1)
            if inside.any():
                values = variance_of(centres[feasible][inside])
                k = int(np.argmax(values))
                if values[k] > best:
                    best, best_at = float(values[k]), centres[feasible][inside][k]
        threshold = best * (1.0 + tolerance)
        done = child_upper <= threshold
        if done.any():
            closed_max = max(closed_max, float(child_upper[done].max()))
        open_ = ~done
        lo = np.vstack([lo, sub_lo[open_]])
        hi = np.vstack([hi, sub_hi[open_]])
        upper = np.concatenate([upper, child_upper[open_]])
        axes = np.concatenate([axes, child_axes[open_]])
        meter.update(clo.shape[0])
    meter.__exit__(None, None, None)
    if debug:
        widths = (hi - lo) / scale
        print("open", lo.shape[0], "max width", widths.max(axis=0) if lo.shape[0] else None,
              "median", np.median(widths, axis=0) if lo.shape[0] else None,
              "upper", np.sort(upper)[-5:], "closed", closed_max, "inf", np.isinf(upper).sum())
    bound = max(closed_max, float(upper.max()) if upper.size else -np.inf, best)
    return ProvenBound(upper_bound=bound, best_variance=best, best_pose=best_at,
                       gap_closed=bound <= best * (1.0 + tolerance) and upper.size == 0,
                       boxes=evaluated, seconds=time.perf_counter() - start,
                       parameters=variance.parameters)
