r"""The Gough platform as a Pinocchio model with six ball-joint loop closures.

The open tree (platform on a free-flyer; per leg a universal joint and a prismatic joint) has
:math:`n_q = 25`, :math:`n_v = 24`.  Six :class:`pinocchio.PointAnchorConstraintModel` close
the loops: each pins the tip of leg :math:`i` to platform anchor :math:`b_i` (3 equations, 18
in all).  With the prismatic coordinates held at the readings, the 18 remaining velocity
coordinates (platform 6, universal joints 12) are square, so forward kinematics is Newton on

.. math::  r(q) = 0, \qquad \delta v_f = -J_f^{-1} r, \qquad q \leftarrow q \oplus \delta v_f,

with :math:`J = [J_f\; J_a]` the stacked constraint Jacobian split into free and actuated
columns.  The closed-chain platform Jacobian follows from :math:`J_f \dot v_f + J_a \dot L = 0`:

.. math::  J_X = J^{\mathrm{frame}}_f (-J_f^{-1} J_a) + J^{\mathrm{frame}}_a ,

mapping leg rates to the platform twist :math:`[v, \omega]` (LOCAL_WORLD_ALIGNED).  It is the
inverse of the analytic inverse Jacobian :func:`gough_pin.kinematics.closed_form.inverse_jacobian`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from gough_pin.errors import (
    ForwardKinematicsError,
    GeometryError,
    MeasurementError,
    PoseError,
    UnreachablePoseError,
)
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.feasibility import FeasibilityReport, feasibility_report, feasible_mask
from gough_pin.kinematics.geometry import Geometry
from gough_pin.kinematics.urdf import UrdfModel, model_from_geometry, read_urdf
from gough_pin.kinematics.workspace import Workspace, explore_workspace
from gough_pin.pose import (
    FloatArray,
    as_pose_batch,
    euler_from_rotation,
    euler_rate_matrix,
    rotation_matrices,
)

if TYPE_CHECKING:
    from gough_pin.kinematics.model_import.importer import ImportedModel

#: Closure residual below which a configuration counts as assembled, as a fraction of the
#: platform's length scale (mean home leg length): 1e-12 m on a 1 m platform, 1e-15 m on a
#: 1 mm stage, where an absolute 1e-12 m would be six orders looser than the mechanism.
CLOSURE_TOLERANCE = 1e-12
#: Condition number of the square FK Jacobian above which FK reports a singularity.
SINGULAR_CONDITION = 1e10


def as_reading_batch(readings: ArrayLike, name: str = "readings") -> tuple[FloatArray, bool]:
    """Readings as ``(n, 6)`` (m) plus whether one set was given; NaN or bad shape raise."""
    array = np.asarray(readings, dtype=float)
    single = array.ndim == 1
    batch = array[None, :] if single else array
    if batch.ndim != 2 or batch.shape[1] != 6:
        raise MeasurementError(f"{name} must have shape (6,) or (n, 6) (m); got {array.shape}")
    bad = ~np.isfinite(batch)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise MeasurementError(f"{name} row {row} leg {col + 1} is not finite ({batch[row, col]})")
    return batch, single


@dataclass(frozen=True)
class ForwardBatchResult:
    """Batched forward kinematics: poses ``(n, 6)``, which converged, final residuals (m)."""

    poses: FloatArray
    converged: np.ndarray
    residual_m: FloatArray
    iterations: int


class Platform:
    """A Gough platform: geometry, Pinocchio model with loop closures and kinematics.

    Build with :func:`gough_pin.load_platform` (bundled default, a URDF or a geometry YAML) or
    :meth:`from_geometry`.
    """

    def __init__(self, urdf_model: UrdfModel) -> None:
        self.geometry: Geometry = urdf_model.geometry
        self.model: pin.Model = urdf_model.model
        self.data: pin.Data = self.model.createData()
        self.source: Path = urdf_model.urdf_path
        #: The user's own model when the platform was imported from a foreign URDF
        #: (:meth:`from_imported`), else ``None``.
        self.imported: ImportedModel | None = None
        #: The platform's length scale [m] (:attr:`Geometry.length_scale_m`): every length
        #: tolerance of the kinematics is relative to it.
        self.length_scale_m: float = self.geometry.length_scale_m
        self._workspace: dict[tuple[int, int], Workspace] = {}
        model = self.model
        self.platform_frame_id: int = model.getFrameId("platform")
        platform_joint = model.joints[urdf_model.platform_joint_id]
        self._platform_q = slice(platform_joint.idx_q, platform_joint.idx_q + 7)
        self._leg_q = [
            tuple(model.joints[j].idx_q for j in ids) for ids in urdf_model.leg_joint_ids
        ]
        self.actuated_v = np.array([model.joints[ids[2]].idx_v for ids in urdf_model.leg_joint_ids])
        self.free_v = np.setdiff1d(np.arange(model.nv), self.actuated_v)
        self.actuated_q = np.array([q[2] for q in self._leg_q])
        #: One :class:`pinocchio.PointAnchorConstraintModel` per ball joint (leg tip on joint 1,
        #: platform anchor on joint 2), and their datas.
        self.constraint_models: list[pin.PointAnchorConstraintModel] = []
        for tip_id, anchor_id in urdf_model.closure_frame_ids:
            tip, anchor = model.frames[tip_id], model.frames[anchor_id]
            self.constraint_models.append(pin.PointAnchorConstraintModel(
                model, tip.parentJoint, tip.placement, anchor.parentJoint, anchor.placement
            ))
        self.constraint_datas = [cm.createData() for cm in self.constraint_models]
        # orientation of each universal joint's first axis frame in the base frame
        self._base_joint_rotations = np.stack(
            [model.jointPlacements[ids[0]].rotation for ids in urdf_model.leg_joint_ids]
        )
        home = self.feasibility(self.geometry.home_pose)
        if not home.feasible[0]:  # e.g. legs colliding: every later search would be vain
            raise GeometryError(
                f"{self.source}: the home pose is not feasible: "
                f"{'; '.join(home.violations(0))} (check 'home_pose', 'leg_diameter', the "
                "cones and 'pose_limits')")

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_geometry(cls, geometry: Geometry) -> Platform:
        """Build from a geometry through its URDF text (no file written)."""
        return cls(model_from_geometry(geometry))

    @classmethod
    def from_imported(cls, imported: ImportedModel) -> Platform:
        """Build from a foreign model imported by
        :func:`gough_pin.kinematics.model_import.import_urdf`: the kinematics run on the identified
        geometry, the viewer draws the user's model."""
        platform = cls.from_geometry(imported.geometry)
        platform.imported = imported
        platform.source = imported.urdf_path
        return platform

    @classmethod
    def from_urdf(cls, urdf_path: str | os.PathLike[str]) -> Platform:
        """Load a URDF and its ``.closures.yaml`` side file."""
        return cls(read_urdf(urdf_path))

    def __repr__(self) -> str:
        return f"Platform({self.source}, nq={self.model.nq}, nv={self.model.nv}, {self.geometry!r})"

    # ------------------------------------------------------------------ inverse kinematics
    def inverse_kinematics(self, poses: ArrayLike) -> FloatArray:
        """Readings (m) of poses ``(6,)`` -> ``(6,)`` or ``(n, 6)`` -> ``(n, 6)`` (closed form).

        Unchecked: the leg equations' values, also beyond the stroke or through colliding
        legs (the maths needs them so).  To command the machine use :meth:`command_readings`.
        """
        batch, single = as_pose_batch(poses)
        g = self.geometry
        result = closed_form.readings(batch, g.base_anchors, g.platform_anchors, g.leg_offsets)
        return result[0] if single else result

    def command_readings(self, poses: ArrayLike, check: bool = True) -> FloatArray:
        """The readings (m) to command for poses ``(6,)`` or ``(n, 6)`` [m, rad]: the
        inverse kinematics, with (``check=True``) every constraint of :meth:`feasibility`
        checked first (stroke, cones, leg clearance, pose limits).  An infeasible pose raises
        :class:`~gough_pin.errors.InfeasibleCommandError` naming the pose row, the leg and by
        how much; nothing is returned for the others then."""
        from gough_pin.errors import InfeasibleCommandError

        batch, single = as_pose_batch(poses)
        if check:
            report = self.feasibility(batch)
            bad = np.flatnonzero(~report.feasible)
            if bad.size:
                shown = "; ".join(f"pose row {k} {np.round(batch[k], 6).tolist()}: "
                                  f"{', '.join(report.violations(k))}" for k in bad[:5])
                more = f" (and {bad.size - 5} more)" if bad.size > 5 else ""
                raise InfeasibleCommandError(
                    f"{bad.size} of {len(batch)} pose(s) cannot be commanded on {self.source}: "
                    f"{shown}{more}", rows=tuple(int(k) for k in bad))
        result = self.inverse_kinematics(batch)
        return result[0] if single else result

    def configuration(self, pose: ArrayLike) -> FloatArray:
        """The full Pinocchio configuration ``q (25,)`` assembling the platform at ``pose``
        (``(n, 25)`` for a batch of poses).

        Universal-joint angles come in closed form from the leg direction expressed in the
        first revolute joint's frame, :math:`d = R_{0}^T u = R_x(\\theta_1) R_y(\\theta_2) e_z
        = (\\sin\\theta_2, -\\sin\\theta_1\\cos\\theta_2, \\cos\\theta_1\\cos\\theta_2)`.
        """
        batch, single = as_pose_batch(pose)
        if not single:  # a batch: one configuration per pose, (n, 25); (0, 25) when empty
            return np.stack([self.configuration(p) for p in batch]) if len(batch) else \
                np.empty((0, self.model.nq))
        g = self.geometry
        legs, _ = closed_form.leg_vectors(batch, g.base_anchors, g.platform_anchors)
        lengths = np.linalg.norm(legs[0], axis=1)
        units = legs[0] / lengths[:, None]
        local = np.einsum("kji,kj->ki", self._base_joint_rotations, units)
        if np.any(local[:, 2] <= 1e-9):
            leg = int(np.argmin(local[:, 2]))
            raise UnreachablePoseError(
                f"pose {batch[0].tolist()}: leg {leg + 1} points at or beyond 90 deg from its "
                "universal joint's axis (universal-joint singularity)"
            )
        q = pin.neutral(self.model)
        for leg, (iq1, iq2, iqp) in enumerate(self._leg_q):
            q[iq1] = np.arctan2(-local[leg, 1], local[leg, 2])
            q[iq2] = np.arcsin(np.clip(local[leg, 0], -1.0, 1.0))
            q[iqp] = lengths[leg] - g.leg_offsets[leg]
        q[self._platform_q] = self._platform_q_from_pose(batch[0])
        return q

    @staticmethod
    def _platform_q_from_pose(pose: FloatArray) -> FloatArray:
        rot = rotation_matrices(pose[None, 3:])[0]
        quat = pin.Quaternion(rot)
        return np.concatenate([pose[:3], quat.coeffs()])

    def pose_from_configuration(self, q: ArrayLike) -> FloatArray:
        """The platform pose ``(6,)`` [m, rad] held in a full configuration ``q``."""
        q = self._configuration_vector(q)
        platform = q[self._platform_q]
        rot = pin.Quaternion(platform[6], *platform[3:6]).toRotationMatrix()
        return np.concatenate([platform[:3], euler_from_rotation(rot[None])[0]])

    def _configuration_vector(self, q: ArrayLike) -> FloatArray:
        """``q`` as a finite ``(nq,)`` vector, or a :class:`PoseError` naming the shape (not
        Pinocchio's multi-line C++ message)."""
        vector = np.asarray(q, dtype=float)
        if vector.shape != (self.model.nq,):
            raise PoseError(f"configuration q must have shape ({self.model.nq},) for this "
                            f"model, got {vector.shape}")
        if not np.all(np.isfinite(vector)):
            raise PoseError("configuration q holds a non-finite number")
        return vector

    # ------------------------------------------------------------------ closures
    def closure_residual(self, q: ArrayLike) -> FloatArray:
        """Stacked closure residuals ``(18,)`` [m] of configuration ``q`` (leg tip - anchor)."""
        q = self._configuration_vector(q)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        residual = np.empty(3 * len(self.constraint_models))
        for k, (cm, cd) in enumerate(zip(self.constraint_models, self.constraint_datas)):
            cm.calc(self.model, self.data, cd)
            residual[3 * k : 3 * k + 3] = cd.constraint_position_error
        return residual

    def constraint_jacobian(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Closure residual ``(18,)`` and its Jacobian ``(18, 24)`` w.r.t. the velocity ``v``.

        Call order matters (Pinocchio gives a silently wrong Jacobian otherwise):
        ``forwardKinematics`` -> ``computeJointJacobians`` -> ``calc`` -> ``jacobian``.
        """
        q = self._configuration_vector(q)
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        residual = np.empty(3 * len(self.constraint_models))
        jac = np.empty((residual.size, model.nv))
        for k, (cm, cd) in enumerate(zip(self.constraint_models, self.constraint_datas)):
            cm.calc(model, data, cd)
            residual[3 * k : 3 * k + 3] = cd.constraint_position_error
            jac[3 * k : 3 * k + 3] = cm.jacobian(model, data, cd)
        return residual, jac

    # ------------------------------------------------------------------ forward kinematics
    def forward_kinematics(
        self,
        readings: ArrayLike,
        guess: ArrayLike | None = None,
        continuation_steps: int = 0,
        tolerance_m: float | None = None,
        max_iterations: int = 50,
    ) -> FloatArray:
        """The pose ``(6,)`` whose readings are ``readings (6,)`` [m], by Pinocchio Newton.

        Starts from ``guess`` (default the home pose).  With ``continuation_steps = k > 0`` the
        readings move from the guess's readings to the target in ``k`` straight steps in reading
        space, each solved by Newton from the previous one, which keeps the solution on the
        guess's assembly branch.  ``tolerance_m`` defaults to :data:`CLOSURE_TOLERANCE` times
        the length scale.  Raises :class:`ForwardKinematicsError` (with the residual)
        when Newton does not converge or meets a singular Jacobian.
        """
        tolerance_m = self._tolerance(tolerance_m)
        target, single = as_reading_batch(readings)
        if not single:  # a batch: Pinocchio Newton row by row (forward_kinematics_batch is
            # the vectorized closed-form solver for many rows); (0, 6) when empty
            if not len(target):
                return np.empty((0, 6))
            return np.stack([self.forward_kinematics(r, guess, continuation_steps, tolerance_m,
                                                     max_iterations) for r in target])
        start = self.geometry.home_pose if guess is None else as_pose_batch(guess, "guess")[0][0]
        q = self.configuration(start)
        start_readings = q[self.actuated_q].copy()
        for step in range(1, continuation_steps + 1):
            fraction = step / (continuation_steps + 1)
            q = self._newton(q, start_readings + fraction * (target[0] - start_readings),
                             1e3 * tolerance_m, max_iterations)
        q = self._newton(q, target[0], tolerance_m, max_iterations)
        return self.pose_from_configuration(q)

    def _tolerance(self, tolerance_m: float | None) -> float:
        return CLOSURE_TOLERANCE * self.length_scale_m if tolerance_m is None else tolerance_m

    def _newton(self, q: FloatArray, readings: FloatArray, tolerance_m: float,
                max_iterations: int) -> FloatArray:
        q = q.copy()
        q[self.actuated_q] = readings
        norm = np.inf
        for _ in range(max_iterations):
            residual, jac = self.constraint_jacobian(q)
            norm = float(np.abs(residual).max())
            if norm < tolerance_m:
                return q
            jac_free = jac[:, self.free_v]
            if np.linalg.cond(jac_free) > SINGULAR_CONDITION:
                raise ForwardKinematicsError(
                    f"forward kinematics of readings {readings.tolist()} m met a singular "
                    f"closure Jacobian (residual {norm:.3g} m)", residual_m=norm)
            step = np.zeros(self.model.nv)
            step[self.free_v] = -np.linalg.solve(jac_free, residual)
            q = pin.integrate(self.model, q, step)
            q[self.actuated_q] = readings
        raise ForwardKinematicsError(
            f"forward kinematics of readings {readings.tolist()} m did not converge in "
            f"{max_iterations} iterations (residual {norm:.3g} m > {tolerance_m:g} m)",
            residual_m=norm,
        )

    def solve_forward_batch(
        self,
        readings: ArrayLike,
        guess: ArrayLike | None = None,
        tolerance_m: float | None = None,
        max_iterations: int = 30,
    ) -> ForwardBatchResult:
        r"""Vectorized Newton on the closed-form leg equations for many reading sets.

        Solves :math:`f(X) = L(X) - L^\ast = 0` for every row at once with
        :math:`\partial L/\partial X = J_{inv}(X)\,\mathrm{diag}(I, E(q))`, :math:`E` the
        Euler-rate matrix.  Rows that do not converge are flagged, never returned silently.
        ``tolerance_m`` on the readings defaults to :data:`CLOSURE_TOLERANCE` times the length
        scale.
        """
        # Not closed_form.forward_kinematics_many (the T-robot solver), on purpose: that one
        # stops on the Newton step (iterating to round-off) and caps steps, this one stops on
        # the reading residual; serving these callers with it moved converged poses by up to
        # 2.2e-12 rad and was 1.2-1.9x slower on 2000 rows from home (three runs)
        # (benchmarks/bench_forward_batch.py).
        tolerance_m = self._tolerance(tolerance_m)
        target, _ = as_reading_batch(readings)
        n = target.shape[0]
        if guess is None:
            poses = np.tile(self.geometry.home_pose, (n, 1))
        else:
            poses = np.array(np.broadcast_to(as_pose_batch(guess, "guess")[0], (n, 6)))
        g = self.geometry
        residual = np.full(n, np.inf)
        active = np.ones(n, dtype=bool)
        iterations = 0
        for iterations in range(1, max_iterations + 1):  # noqa: B007 (reported)
            current = poses[active]
            current_readings, jac = closed_form.readings_and_inverse_jacobian(
                current, g.base_anchors, g.platform_anchors, g.leg_offsets
            )
            error = current_readings - target[active]
            residual[active] = np.abs(error).max(axis=1)
            done = residual[active] < tolerance_m
            if done.all():
                active[active] = False
                break
            if done.any():
                index = np.flatnonzero(active)
                active[index[done]] = False
                current, error, jac = current[~done], error[~done], jac[~done]
            # d(readings)/d(Euler angles) = J_omega @ E(q)
            jac[:, :, 3:] = jac[:, :, 3:] @ euler_rate_matrix(current[:, 3:])
            try:
                step = np.linalg.solve(jac, -error[:, :, None])[:, :, 0]
            except np.linalg.LinAlgError:
                step = np.stack([np.linalg.lstsq(j, -e, rcond=None)[0] for j, e in zip(jac, error)])
            poses[active] = current + step
        converged = residual < tolerance_m
        poses[~np.isfinite(poses).all(axis=1)] = np.nan
        return ForwardBatchResult(poses=poses, converged=converged, residual_m=residual,
                                  iterations=iterations)

    def solve_by_continuation(self, readings: ArrayLike, guess: ArrayLike | None = None,
                              steps: int = 4) -> ForwardBatchResult:
        """:meth:`solve_forward_batch` along straight paths in reading space: from each
        guess's own readings (default the home pose) to ``readings (n, 6)`` in ``steps + 1``
        solves, which keeps each row on its guess's assembly branch.  A row is converged only
        if every step converged; the others keep their last converged pose."""
        target, _ = as_reading_batch(readings)
        n = target.shape[0]
        start_pose = self.geometry.home_pose if guess is None else guess
        poses = np.array(np.broadcast_to(as_pose_batch(start_pose, "guess")[0], (n, 6)))
        start = self.inverse_kinematics(poses)
        converged = np.ones(n, dtype=bool)
        residual = np.zeros(n)
        iterations = 0
        for step in range(1, steps + 2):
            fraction = step / (steps + 1)
            rows = np.flatnonzero(converged)  # a row lost at one step stays lost: skip it
            if rows.size == 0:
                break
            result = self.solve_forward_batch((start + fraction * (target - start))[rows],
                                              guess=poses[rows])
            residual[rows] = result.residual_m
            iterations = max(iterations, result.iterations)
            ok = result.converged
            poses[rows[ok]] = result.poses[ok]
            converged[rows[~ok]] = False
        return ForwardBatchResult(poses=poses, converged=converged, residual_m=residual,
                                  iterations=iterations)

    def forward_kinematics_batch(
        self, readings: ArrayLike, guess: ArrayLike | None = None,
        tolerance_m: float | None = None
    ) -> FloatArray:
        """Poses ``(n, 6)`` of reading sets ``(n, 6)``; raises if any row fails to converge."""
        result = self.solve_forward_batch(readings, guess=guess, tolerance_m=tolerance_m)
        if not result.converged.all():
            bad = np.flatnonzero(~result.converged)
            raise ForwardKinematicsError(
                f"batched forward kinematics did not converge for {bad.size} row(s), first row "
                f"{bad[0]} (residual {result.residual_m[bad[0]]:.3g} m)",
                residual_m=float(result.residual_m[bad[0]]),
            )
        return result.poses

    # ------------------------------------------------------------------ Jacobians
    def inverse_jacobian(self, poses: ArrayLike) -> FloatArray:
        """Analytic inverse Jacobian ``(6, 6)`` or ``(n, 6, 6)``: rows ``[u_i, (R b_i) x u_i]``."""
        batch, single = as_pose_batch(poses)
        jac = closed_form.inverse_jacobian(batch, self.geometry.base_anchors,
                                           self.geometry.platform_anchors)
        return jac[0] if single else jac

    def jacobian(self, pose: ArrayLike) -> FloatArray:
        """Closed-chain platform Jacobian ``(6, 6)`` from Pinocchio: leg rates (m/s) ->
        platform twist ``[v (m/s), omega (rad/s)]``, LOCAL_WORLD_ALIGNED (base-frame axes)."""
        batch, single = as_pose_batch(pose)
        if not single:  # a batch: (n, 6, 6); (0, 6, 6) when empty
            return np.stack([self.jacobian(p) for p in batch]) if len(batch) else \
                np.empty((0, 6, 6))
        q = self.configuration(batch[0])
        residual, jac_c = self.constraint_jacobian(q)
        frame_jac = pin.getFrameJacobian(
            self.model, self.data, self.platform_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        jac_f, jac_a = jac_c[:, self.free_v], jac_c[:, self.actuated_v]
        free_rates = -np.linalg.solve(jac_f, jac_a)
        return frame_jac[:, self.free_v] @ free_rates + frame_jac[:, self.actuated_v]

    def conditioning(self, poses: ArrayLike, length_scale_m: float | None = None) -> FloatArray:
        """Inverse condition number in ``(0, 1]`` of the inverse Jacobian (0 = singular).

        Angular columns are multiplied by ``length_scale_m`` (default the mean platform anchor
        radius) so that the measure does not depend on mixing metres and radians.
        """
        batch, single = as_pose_batch(poses)
        scale = (
            float(np.linalg.norm(self.geometry.platform_anchors, axis=1).mean())
            if length_scale_m is None else length_scale_m
        )
        jac = closed_form.inverse_jacobian(batch, self.geometry.base_anchors,
                                           self.geometry.platform_anchors)
        jac[:, :, 3:] /= scale
        singular_values = np.linalg.svd(jac, compute_uv=False)
        result = singular_values[:, -1] / singular_values[:, 0]
        return result[0] if single else result

    # ------------------------------------------------------------------ feasibility
    def feasibility(self, poses: ArrayLike) -> FeasibilityReport:
        """Constraint margins of poses ``(6,)`` or ``(n, 6)``; see
        :mod:`gough_pin.kinematics.feasibility`."""
        batch, _ = as_pose_batch(poses)
        return feasibility_report(self.geometry, batch)

    def is_feasible(self, poses: ArrayLike) -> np.ndarray:
        """``(n,)`` (or a bool for one pose) True where every constraint holds."""
        batch, single = as_pose_batch(poses)
        feasible = feasible_mask(self.geometry, batch)
        return bool(feasible[0]) if single else feasible

    def workspace(self, samples: int = 3000, seed: int = 0) -> Workspace:
        """The explored feasible workspace
        (:func:`gough_pin.kinematics.workspace.explore_workspace`), computed once per ``(samples,
        seed)`` and kept."""
        key = (int(samples), int(seed))
        if key not in self._workspace:
            self._workspace[key] = explore_workspace(self, samples=samples, seed=seed)
        return self._workspace[key]

    def workspace_limits(self, samples: int = 3000, seed: int = 0) -> FloatArray:
        """Extent ``(6, 2)`` ``[min, max]`` of each pose coordinate over the feasible
        workspace [m, rad], from the exploration of :meth:`workspace` (not from bisection
        along the axes from home, which fails when home sits at a stroke end)."""
        return self.workspace(samples, seed).limits.copy()
