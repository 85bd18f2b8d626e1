r"""The forward measurement model through the closed chain, and its parameter Jacobian.

Unknowns :math:`\theta = [g, \gamma, \delta, t]` (:class:`ParameterLayout`): the 42 geometric
parameters :math:`g` (leg by leg ``[a_i, b_i, l_i]``), optional encoder gains
:math:`\gamma_i` (the true stroke is :math:`(1 + \gamma_i) L_i`), the device frame's right
perturbation :math:`\delta` and the :math:`k` target positions :math:`t`
(:mod:`gough_pin.measurement.devices`).  The predicted measurement at measured readings
:math:`L` is the device's view of the forward kinematics of the candidate geometry,
:math:`y(\theta, L) = m(X(\theta, L), \delta, t)`, where :math:`X` solves the closures

.. math::  h_i(X, \theta) = \lVert P + R b_i - a_i \rVert - (1 + \gamma_i) L_i - l_i = 0 .

By implicit differentiation, :math:`\partial h/\partial X\, dX + \partial h/\partial\theta\,
d\theta = 0`, and :math:`(\partial h/\partial X)^{-1}` is the closed-chain platform Jacobian
:math:`J_X` (leg rates to platform twist) that :meth:`gough_pin.Platform.jacobian` takes from
Pinocchio's loop-closure constraint Jacobians:

.. math::  \frac{dX}{d\theta} = -J_X \frac{\partial h}{\partial \theta}, \qquad
           \frac{\partial h_i}{\partial a_i} = -u_i^T,\;
           \frac{\partial h_i}{\partial b_i} = (R^T u_i)^T,\;
           \frac{\partial h_i}{\partial l_i} = -1,\;
           \frac{\partial h_i}{\partial \gamma_i} = -L_i,

(:math:`u_i` the unit leg vector), then :math:`dy/d\theta = (\partial m/\partial X)\,
dX/d\theta` plus the device's own columns.  ``platform_jacobian="closed-form"`` inverts the
closed-form inverse Jacobian instead (the same matrix to 1e-15, tested; used where thousands of
fits run, as in a Monte Carlo).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from gough_pin.errors import ForwardKinematicsError
from gough_pin.kinematics import closed_form
from gough_pin.kinematics.geometry import N_LEGS, N_PARAMETERS, Geometry, parameter_names
from gough_pin.measurement.devices import Device
from gough_pin.pose import FloatArray, rotation_matrices

PLATFORM_JACOBIANS = ("pinocchio", "closed-form")
#: Reading residual of an accepted forward-kinematics solution, relative to the length scale.
FK_TOLERANCE = 1e-10


@dataclass(frozen=True)
class ParameterLayout:
    """Which unknowns are estimated, and where they sit in :math:`\theta`: the geometry, the
    encoder gains, the instrument's base-side unknowns (``device_frame``: a device frame's
    perturbation, or a ballbar's table balls) and its platform-side unknowns (``targets``:
    target points, a ballbar's platform ball).  ``base_names`` / ``platform_names``: the
    instrument's unknown names (:meth:`for_device`; default a device frame and ``n_targets``
    target points).  The slices are computed once per layout (a fit asks for them thousands
    of times)."""

    n_targets: int = 0
    gains: bool = False
    device_frame: bool = False
    targets: bool = False
    base_names: tuple[str, ...] | None = None
    platform_names: tuple[str, ...] | None = None

    @classmethod
    def for_device(cls, device: Any, gains: bool = False, base_unknown: bool = True,
                   platform_unknown: bool = True) -> ParameterLayout:
        """The layout of ``device``'s own unknowns (the instrument protocol,
        :mod:`gough_pin.measurement.devices`); a side with no unknowns is never estimated."""
        base, platform = tuple(device.base_unknown_names), tuple(device.platform_unknown_names)
        return cls(n_targets=len(platform) // 3, gains=gains,
                   device_frame=base_unknown and bool(base),
                   targets=platform_unknown and bool(platform), base_names=base,
                   platform_names=platform)

    def _base(self) -> tuple[str, ...]:
        if self.base_names is not None:
            return self.base_names
        return ("frame_vx", "frame_vy", "frame_vz", "frame_wx", "frame_wy", "frame_wz")

    def _platform(self) -> tuple[str, ...]:
        if self.platform_names is not None:
            return self.platform_names
        return tuple(f"t{j + 1}_{axis}" for j in range(self.n_targets) for axis in "xyz")

    @cached_property
    def geometry(self) -> slice:
        return slice(0, N_PARAMETERS)

    @cached_property
    def gain_slice(self) -> slice:
        start = N_PARAMETERS
        return slice(start, start + (N_LEGS if self.gains else 0))

    @cached_property
    def frame_slice(self) -> slice:
        """The base-side unknowns (a device frame's perturbation, table balls)."""
        start = self.gain_slice.stop
        return slice(start, start + (len(self._base()) if self.device_frame else 0))

    @cached_property
    def target_slice(self) -> slice:
        """The platform-side unknowns (targets, the platform ball)."""
        start = self.frame_slice.stop
        return slice(start, start + (len(self._platform()) if self.targets else 0))

    @cached_property
    def size(self) -> int:
        return self.target_slice.stop

    def names(self) -> list[str]:
        names = parameter_names()
        if self.gains:
            names += [f"gain{i + 1}" for i in range(N_LEGS)]
        if self.device_frame:
            names += list(self._base())
        if self.targets:
            names += list(self._platform())
        return names


@dataclass(frozen=True)
class ForwardModel:
    """Predicted device measurements of a candidate :math:`\\theta` (module docstring).

    ``device``: the nominal device (its frame and targets are the origin of :math:`\\delta`
    and the nominal :math:`t`); ``nominal``: the drawing (range, limits, home)."""

    nominal: Geometry
    device: Device
    layout: ParameterLayout
    platform_jacobian: str = "pinocchio"

    def __post_init__(self) -> None:
        if self.platform_jacobian not in PLATFORM_JACOBIANS:
            raise ValueError(f"platform_jacobian must be one of {PLATFORM_JACOBIANS}")
        if self.layout.targets and len(self.layout._platform()) != len(
                self.device.platform_unknown_names):
            raise ValueError("the layout's target count differs from the device's")

    @property
    def rows(self) -> int:
        return self.device.rows

    def initial_vector(self) -> FloatArray:
        """:math:`\\theta` of the drawing: nominal geometry, zero gains, zero frame
        perturbation, nominal targets."""
        theta = np.zeros(self.layout.size)
        theta[self.layout.geometry] = self.nominal.parameter_vector()
        if self.layout.device_frame:
            theta[self.layout.frame_slice] = self.device.base_unknowns()
        if self.layout.targets:
            theta[self.layout.target_slice] = self.device.platform_unknowns()
        return theta

    # ------------------------------------------------------------------ unpacking
    def gains(self, theta: FloatArray) -> FloatArray:
        return theta[self.layout.gain_slice] if self.layout.gains else np.zeros(N_LEGS)

    def device_at(self, theta: FloatArray) -> Device:
        """The device of :math:`\\theta` (a frame ``device_from_base @ exp(delta)``, targets,
        ball centres: the instrument's own unknowns)."""
        device = self.device
        if self.layout.device_frame:
            device = device.with_base_unknowns(theta[self.layout.frame_slice])
        if self.layout.targets:
            device = device.with_platform_unknowns(theta[self.layout.target_slice])
        return device

    def geometry_at(self, theta: FloatArray) -> Geometry:
        return self.nominal.with_parameters(theta[self.layout.geometry])

    def effective_readings(self, theta: FloatArray, readings: FloatArray) -> FloatArray:
        return readings * (1.0 + self.gains(theta))[None, :]

    # ------------------------------------------------------------------ model
    def poses(self, theta: FloatArray, readings: FloatArray, guess: FloatArray) -> FloatArray:
        """Forward kinematics ``(n, 6)`` of the candidate geometry at the measured readings
        (Newton from ``guess``); :class:`ForwardKinematicsError` if a row does not close."""
        parameters = theta[self.layout.geometry][None]
        poses, residual = closed_form.forward_kinematics_many(
            parameters, self.effective_readings(theta, readings), guess,
            self.nominal.length_scale_m)
        bad = np.flatnonzero(residual[0] > FK_TOLERANCE * self.nominal.length_scale_m)
        if bad.size:
            raise ForwardKinematicsError(
                f"forward kinematics of the candidate geometry did not close at reading row "
                f"{int(bad[0])} (residual {residual[0, bad[0]]:.3g} m): the estimate left the "
                "region where the readings are reachable")
        return poses[0]

    def predict(self, theta: FloatArray, readings: FloatArray, guess: FloatArray
                ) -> tuple[FloatArray, FloatArray]:
        """Predicted device rows ``(n, m)`` and the poses ``(n, 6)`` they come from."""
        poses = self.poses(theta, readings, guess)
        return self.device_at(theta).measure(poses), poses

    def platform_twist_jacobian(self, theta: FloatArray, poses: FloatArray) -> FloatArray:
        """:math:`J_X` ``(n, 6, 6)`` of the candidate geometry at ``poses``."""
        g = theta[self.layout.geometry].reshape(N_LEGS, 7)
        if self.platform_jacobian == "closed-form":
            return np.linalg.inv(closed_form.inverse_jacobian(poses, g[:, 0:3], g[:, 3:6]))
        from gough_pin.kinematics.platform import Platform

        return Platform.from_geometry(self.geometry_at(theta)).jacobian(poses)

    def closure_jacobian(self, theta: FloatArray, poses: FloatArray, readings: FloatArray
                         ) -> FloatArray:
        """:math:`\\partial h / \\partial [g, \\gamma]` ``(n, 6, 42 (+6))`` (module docstring)."""
        g = theta[self.layout.geometry].reshape(N_LEGS, 7)
        rot = rotation_matrices(poses[:, 3:])
        legs = poses[:, None, :3] + np.einsum("nij,kj->nki", rot, g[:, 3:6]) - g[None, :, 0:3]
        units = legs / np.linalg.norm(legs, axis=2, keepdims=True)
        width = N_PARAMETERS + (N_LEGS if self.layout.gains else 0)
        jac = np.zeros((len(poses), N_LEGS, width))
        for i in range(N_LEGS):
            jac[:, i, 7 * i:7 * i + 3] = -units[:, i]
            jac[:, i, 7 * i + 3:7 * i + 6] = np.einsum("nji,nj->ni", rot, units[:, i])
            jac[:, i, 7 * i + 6] = -1.0
            if self.layout.gains:
                jac[:, i, N_PARAMETERS + i] = -readings[:, i]
        return jac

    def closure_leg_rows_many(self, thetas: FloatArray, poses: FloatArray,
                              readings: FloatArray,
                              leg_jacobians: tuple[FloatArray, FloatArray] | None = None
                              ) -> tuple[FloatArray, FloatArray]:
        r"""The nonzeros of :meth:`closure_jacobian` of ``T`` iterates ``thetas (T, p)`` at
        poses and readings ``(T, n, 6)``: leg :math:`i`'s closure depends
        only on its own ``[a_i, b_i, l_i]`` (and gain), so row :math:`i` is
        :math:`c_i = [-u_i^T, (R^T u_i)^T, -1 (, -L_i)]` ``(T, n, 6, 7 (+1))`` at the columns
        ``index (6, 7 (+1))`` of :math:`\theta`.  ``leg_jacobians``: the inverse Jacobians
        and :math:`R^T u_i` at these poses when already computed
        (:func:`~gough_pin.kinematics.closed_form.leg_jacobians_many`)."""
        if leg_jacobians is None:
            leg_jacobians = closed_form.leg_jacobians_many(poses, thetas[:, self.layout.geometry])
        inverse, body_units = leg_jacobians
        width = 8 if self.layout.gains else 7
        rows = np.empty((*poses.shape[:2], N_LEGS, width))
        rows[..., 0:3] = -inverse[..., 0:3]  # the inverse Jacobian's rows begin with u_i
        rows[..., 3:6] = body_units
        rows[..., 6] = -1.0
        index = 7 * np.arange(N_LEGS)[:, None] + np.arange(7)[None]
        if self.layout.gains:
            rows[..., 7] = -readings
            index = np.concatenate([index, N_PARAMETERS + np.arange(N_LEGS)[:, None]], axis=1)
        return rows, index

    def jacobian(self, theta: FloatArray, readings: FloatArray, poses: FloatArray
                 ) -> tuple[FloatArray, FloatArray]:
        """:math:`dy/d\\theta` ``(n, m, p)`` at the forward-kinematics ``poses``, and
        :math:`dy/dL` ``(n, m, 6)`` (how reading noise reaches the measurement)."""
        device = self.device_at(theta)
        twist = self.platform_twist_jacobian(theta, poses)  # (n, 6, 6)
        view = device.twist_jacobian(poses)  # (n, m, 6)
        through_chain = -view @ twist @ self.closure_jacobian(theta, poses, readings)
        columns = [through_chain]
        if self.layout.device_frame:
            columns.append(device.base_unknown_jacobian(poses))
        if self.layout.targets:
            columns.append(device.platform_unknown_jacobian(poses))
        gain = (1.0 + self.gains(theta))[None, None, :]
        return np.concatenate(columns, axis=2), view @ twist * gain

    def residuals(self, measured: FloatArray, predicted: FloatArray) -> FloatArray:
        return self.device.residuals(measured, predicted)
