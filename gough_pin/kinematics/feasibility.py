r"""Feasibility of poses: reading range, joint cones and leg-leg clearance.

A pose is feasible when, for every leg :math:`i`,

* the reading :math:`L_i` lies in ``[L_min, L_max]``;
* the base cone angle :math:`\angle(u_i, n^a_i)` and the platform cone angle
  :math:`\angle(R^T u_i, n^b_i)` are within their limits, with :math:`u_i` the leg's unit vector
  and :math:`n^a_i, n^b_i` the neutral axes (the leg directions at the home pose);
* every pair of legs, as segments :math:`[a_i, P + R b_i]`, is at least ``leg_diameter`` apart
  (legs that share a joint, below, are measured away from it);
* the pose is within the controller's ``pose_limits`` (relative to home), when the geometry
  has them.

Legs sharing a joint (3-6, 6-3 and octahedral layouts): two legs whose base anchors (or
platform anchors) are closer than the leg diameter share one joint assembly there, so they do
not collide at it.  Two straight legs of diameter :math:`d` leaving one centre at an angle
:math:`\theta` have axes more than :math:`d` apart beyond the neighbourhood
:math:`s = d / \sin\theta` of the shared end (a point at distance :math:`t` from the centre is
:math:`t \sin\theta` from the other axis, for :math:`\theta \le 90` deg).  Their clearance is
measured on the segments shortened by :math:`s` at the shared end: the bodies are clear when
the shorter leg (length :math:`\ell`) reaches beyond the neighbourhood, with margin

.. math::  \operatorname{dist}(\text{far end of the shorter leg}, \text{other leg}) - d
           = \ell \sin\theta - d \quad (\theta \le 90^\circ), \qquad \ell - d
           \quad (\theta > 90^\circ),

which is negative exactly when the shortened segment is empty (nearly parallel legs lying on
each other over their whole length).  Pairs that share no end use the plain segment distance.

Every margin is "distance to violation": positive means satisfied, negative says by how much
(metres for readings and clearances, radians for cones).  Readings within
:data:`READING_TOLERANCE` times the stroke of a stroke end count as at the end (forward
kinematics of a stroke-end reading returns it to about 1e-15 relative, either side; the
tolerance is relative so that a 1 mm stage and a 10 m simulator are treated alike).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations

import numpy as np

from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import Geometry
from gough_pin.pose import FloatArray, rotation_matrices

#: Fraction of the stroke by which a reading may overshoot a stroke end (round-off).
READING_TOLERANCE = 1e-8
LEG_PAIRS: tuple[tuple[int, int], ...] = tuple(combinations(range(6), 2))
#: First and second leg of each pair of :data:`LEG_PAIRS` (index arrays, built once: the
#: continuous certificate checks a few poses at a time, thousands of times).
_FIRST = np.array([i for i, _ in LEG_PAIRS])
_SECOND = np.array([j for _, j in LEG_PAIRS])


def segment_distances(
    p1: FloatArray, q1: FloatArray, p2: FloatArray, q2: FloatArray
) -> FloatArray:
    """Shortest distances between segments ``[p1, q1]`` and ``[p2, q2]`` (arrays ``(..., 3)``).

    Closed form of the convex quadratic in the two segment parameters ``(s, t)`` clamped to
    ``[0, 1]^2`` (Ericson, *Real-Time Collision Detection*, 5.1.9); segments of nonzero length.
    """
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    f = np.einsum("...i,...i->...", d2, r)
    c = np.einsum("...i,...i->...", d1, r)
    b = np.einsum("...i,...i->...", d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-14 * a * e, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        s_low = np.clip(-c / a, 0.0, 1.0)
        s_high = np.clip((b - c) / a, 0.0, 1.0)
        s = np.where(t < 0.0, s_low, np.where(t > 1.0, s_high, s))
    t = np.clip(t, 0.0, 1.0)
    gap = (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
    return np.sqrt(np.einsum("...i,...i->...", gap, gap))


@dataclass(frozen=True)
class FeasibilityReport:
    """Margins of every constraint for a batch of ``n`` poses (positive = satisfied).

    Attributes:
        reading_margin_m: ``(n, 6)`` ``min(L - L_min, L_max - L)`` plus the tolerance.
        base_cone_margin_rad: ``(n, 6)`` base cone limit minus cone angle.
        platform_cone_margin_rad: ``(n, 6)`` platform cone limit minus cone angle.
        clearance_margin_m: ``(n, 15)`` leg-leg distance minus leg diameter, pairs in
            :data:`LEG_PAIRS` order.
        readings_m: ``(n, 6)`` the readings.
        pose_limit_margin: ``(n, 6)`` distance of each pose coordinate to its controller
            limit [m for x, y, z; rad for q1..q3] (``inf`` when unlimited).
    """

    reading_margin_m: FloatArray
    base_cone_margin_rad: FloatArray
    platform_cone_margin_rad: FloatArray
    clearance_margin_m: FloatArray
    readings_m: FloatArray
    pose_limit_margin: FloatArray

    @property
    def feasible(self) -> np.ndarray:
        """``(n,)`` True where every margin is non-negative."""
        return (
            (self.reading_margin_m.min(axis=1) >= 0)
            & (self.base_cone_margin_rad.min(axis=1) >= 0)
            & (self.platform_cone_margin_rad.min(axis=1) >= 0)
            & (self.clearance_margin_m.min(axis=1) >= 0)
            & (self.pose_limit_margin.min(axis=1) >= 0)
        )

    def min_margins(self) -> FloatArray:
        """``(n, 5)`` worst margin of each constraint family (readings, base cones, platform
        cones, clearance, pose limits)."""
        return np.stack(
            [
                self.reading_margin_m.min(axis=1),
                self.base_cone_margin_rad.min(axis=1),
                self.platform_cone_margin_rad.min(axis=1),
                self.clearance_margin_m.min(axis=1),
                self.pose_limit_margin.min(axis=1),
            ],
            axis=1,
        )

    def margins(self, index: int, length_scale_m: float, stroke_m: float) -> FloatArray:
        """Every margin of pose ``index`` made dimensionless (readings by the stroke, lengths
        by ``length_scale_m``, angles in rad), finite ones only: SQP's inequality
        constraints, equally scaled whatever the platform's size."""
        values = np.concatenate([
            self.reading_margin_m[index] / stroke_m, self.base_cone_margin_rad[index],
            self.platform_cone_margin_rad[index],
            self.clearance_margin_m[index] / length_scale_m,
            self.pose_limit_margin[index, :3] / length_scale_m, self.pose_limit_margin[index, 3:]])
        return values[np.isfinite(values)]

    def violations(self, index: int = 0) -> list[str]:
        """Human-readable list of what fails for pose ``index``, and by how much."""
        messages = []
        for leg in np.flatnonzero(self.reading_margin_m[index] < 0):
            messages.append(
                f"leg {leg + 1} reading {self.readings_m[index, leg]:.6g} m is out of range by "
                f"{-self.reading_margin_m[index, leg]:.3g} m"
            )
        for label, margins in (
            ("base", self.base_cone_margin_rad),
            ("platform", self.platform_cone_margin_rad),
        ):
            for leg in np.flatnonzero(margins[index] < 0):
                messages.append(
                    f"leg {leg + 1} {label} joint exceeds its cone by "
                    f"{np.degrees(-margins[index, leg]):.3g} deg"
                )
        for pair in np.flatnonzero(self.clearance_margin_m[index] < 0):
            i, j = LEG_PAIRS[pair]
            messages.append(
                f"legs {i + 1} and {j + 1} are {-self.clearance_margin_m[index, pair]:.3g} m "
                "closer than the leg diameter"
            )
        for k in np.flatnonzero(self.pose_limit_margin[index] < 0):
            unit = "m" if k < 3 else "rad"
            messages.append(
                f"{'xyz'[k] if k < 3 else f'q{k - 2}'} is {-self.pose_limit_margin[index, k]:.3g}"
                f" {unit} beyond the controller's pose limit")
        return messages


def _reading_margins(geometry: Geometry, poses: FloatArray
                     ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Leg vectors ``(n, 6, 3)``, lengths, readings and reading margins ``(n, 6)``."""
    legs, _ = closed_form.leg_vectors(poses, geometry.base_anchors, geometry.platform_anchors)
    lengths = np.linalg.norm(legs, axis=2)
    readings_m = lengths - geometry.leg_offsets[None, :]
    low, high = geometry.reading_range
    margin = np.minimum(readings_m - low, high - readings_m) + READING_TOLERANCE * (high - low)
    return legs, lengths, readings_m, margin


def _pose_limit_margins(geometry: Geometry, poses: FloatArray) -> FloatArray:
    """``min(X - home - lo, hi - (X - home))`` per coordinate ``(n, 6)`` (``inf`` unlimited)."""
    relative = poses - geometry.home_pose[None, :]
    limits = geometry.pose_limits
    with np.errstate(invalid="ignore"):
        return np.minimum(relative - limits[None, :, 0], limits[None, :, 1] - relative)


def _cone_margins(geometry: Geometry, poses: FloatArray, legs: FloatArray, lengths: FloatArray
                  ) -> tuple[FloatArray, FloatArray]:
    """Base and platform cone margins ``(n, 6)`` [rad]."""
    units = legs / lengths[:, :, None]
    base_axes, platform_axes = geometry.neutral_axes()
    base_limit, platform_limit = geometry.joint_limits_rad
    base_cos = np.einsum("nki,ki->nk", units, base_axes)
    rot = rotation_matrices(poses[:, 3:])
    platform_cos = np.einsum("nji,nkj,ki->nk", rot, units, platform_axes)
    return (base_limit - np.arccos(np.clip(base_cos, -1.0, 1.0)),
            platform_limit - np.arccos(np.clip(platform_cos, -1.0, 1.0)))


def shared_ends(geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """``(15,)`` flags, pairs in :data:`LEG_PAIRS` order: the two legs share their base joint
    (base anchors closer than the leg diameter), and their platform joint (same in the
    platform frame).  A zero leg diameter shares nothing (no clearance check)."""
    return _shared_ends(np.ascontiguousarray(geometry.base_anchors, dtype=float).tobytes(),
                        np.ascontiguousarray(geometry.platform_anchors, dtype=float).tobytes(),
                        float(geometry.leg_diameter))


@lru_cache(maxsize=64)
def _shared_ends(base_bytes: bytes, platform_bytes: bytes, limit: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`shared_ends` of the anchors' bytes (cached: the continuous certificate checks a
    few poses at a time, ~600 times a bound, on one geometry); read-only flags."""
    flags = []
    for raw in (base_bytes, platform_bytes):
        anchors = np.frombuffer(raw).reshape(-1, 3)
        pairs = anchors[_FIRST] - anchors[_SECOND]
        # sqrt of the sum of squares: what np.linalg.norm(axis=1) computes
        shared = np.sqrt((pairs * pairs).sum(axis=1)) < limit
        shared.flags.writeable = False
        flags.append(shared)
    return flags[0], flags[1]


def _shared_end_margins(legs_first: FloatArray, legs_second: FloatArray, diameter: float
                        ) -> FloatArray:
    r"""Margin of leg pairs that share an end (module docstring): distance of the shorter
    leg's far end to the other leg, minus the diameter, :math:`\ell\sin\theta - d`
    (:math:`\ell - d` beyond 90 deg).  ``legs_*``: ``(..., 3)`` vectors from the shared end."""
    length_first = np.linalg.norm(legs_first, axis=-1)
    length_second = np.linalg.norm(legs_second, axis=-1)
    cross = np.linalg.norm(np.cross(legs_first, legs_second), axis=-1)
    dot = np.einsum("...i,...i->...", legs_first, legs_second)
    sine = cross / np.maximum(length_first * length_second, 1e-300)
    shorter = np.minimum(length_first, length_second)
    return np.where(dot > 0, shorter * sine, shorter) - diameter


def _clearance_margins(geometry: Geometry, legs: FloatArray) -> FloatArray:
    """Leg-leg distance minus leg diameter ``(n, 15)`` [m], pairs in :data:`LEG_PAIRS` order;
    pairs sharing a joint measured away from it (module docstring)."""
    tips = geometry.base_anchors[None, :, :] + legs
    first, second = _FIRST, _SECOND
    anchors = np.broadcast_to(geometry.base_anchors[None], tips.shape)
    distances = segment_distances(
        anchors[:, first], tips[:, first], anchors[:, second], tips[:, second]
    )
    margins = distances - geometry.leg_diameter
    shared_base, shared_platform = shared_ends(geometry)
    if shared_base.any():
        pairs = np.flatnonzero(shared_base)
        margins[:, pairs] = _shared_end_margins(legs[:, first[pairs]], legs[:, second[pairs]],
                                                geometry.leg_diameter)
    if shared_platform.any():  # vectors from the shared platform end: -legs
        pairs = np.flatnonzero(shared_platform)
        at_platform = _shared_end_margins(-legs[:, first[pairs]], -legs[:, second[pairs]],
                                          geometry.leg_diameter)
        margins[:, pairs] = np.where(shared_base[pairs], np.minimum(margins[:, pairs],
                                                                    at_platform), at_platform)
    return margins


def feasible_mask(geometry: Geometry, poses: FloatArray) -> np.ndarray:
    """``(n,)`` feasibility, equal to ``feasibility_report(...).feasible`` but cheaper: each
    constraint family is evaluated only on the poses that passed the previous ones, and the
    leg-leg clearance (the costly part) comes last."""
    legs, lengths, _, reading_margin = _reading_margins(geometry, poses)
    ok = (reading_margin >= 0).all(axis=1)
    if geometry.has_pose_limits:
        ok &= (_pose_limit_margins(geometry, poses) >= 0).all(axis=1)
    index = np.flatnonzero(ok)
    base, platform = _cone_margins(geometry, poses[index], legs[index], lengths[index])
    ok[index[((base < 0) | (platform < 0)).any(axis=1)]] = False
    index = np.flatnonzero(ok)
    if index.size:
        ok[index[(_clearance_margins(geometry, legs[index]) < 0).any(axis=1)]] = False
    return ok


def feasibility_report(geometry: Geometry, poses: FloatArray) -> FeasibilityReport:
    """Margins of every constraint for poses ``(n, 6)``."""
    legs, lengths, readings_m, reading_margin = _reading_margins(geometry, poses)
    base, platform = _cone_margins(geometry, poses, legs, lengths)
    return FeasibilityReport(
        reading_margin_m=reading_margin,
        base_cone_margin_rad=base,
        platform_cone_margin_rad=platform,
        clearance_margin_m=_clearance_margins(geometry, legs),
        readings_m=readings_m,
        pose_limit_margin=_pose_limit_margins(geometry, poses),
    )
