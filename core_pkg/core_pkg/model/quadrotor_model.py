"""The quadrotor model of the paper, Eq. (2)-(5), written once for numbers and for CasADi.

The simulator integrates it numerically (``NUMERIC``) and the NMPC builds its prediction model
from the same functions symbolically (``casadi_backend()``): one source of truth.

Model frames (the paper's): world NED, body FRD.
State x (12): p = position in NED [m]; v = velocity in the body frame FRD [m/s];
eta = (phi, theta, psi) ZYX Euler angles of FRD with respect to NED [rad]; omega = body rates in
FRD [rad/s]. Input: rotor thrusts F1..F4 [N] (u = u_eq + du of Eq. (5)), numbered as in Eq. (3).
Conversion to the REP-103 frames of the ROS interface lives in ``core_pkg.model.frames``; the
named state layout in ``core_pkg.model.state``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping, Optional

import numpy as np
import yaml

from core_pkg.model.state import INPUT_SIZE, STATE_SIZE

TABLE1_FILE = Path(__file__).with_name('quadrotor_model.yaml')


def table1() -> dict[str, float]:
    """The paper's Table 1 as written in quadrotor_model.yaml: mass, gravity, inertia, arm
    length, gamma and the thrust limit du_max (SI units)."""
    doc = yaml.safe_load(TABLE1_FILE.read_text())
    return {k: float(v) for k, v in doc['/**']['ros__parameters'].items()}


_TABLE1 = table1()


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters and thrust limit; defaults: Table 1 (quadrotor_model.yaml)."""

    mass: float = _TABLE1['mass']                # m [kg]
    gravity: float = _TABLE1['gravity']          # g [m/s^2]
    jx: float = _TABLE1['jx']                    # J_x [kg m^2]
    jy: float = _TABLE1['jy']                    # J_y [kg m^2]
    jz: float = _TABLE1['jz']                    # J_z [kg m^2]
    arm_length: float = _TABLE1['arm_length']    # L, centre to rotor [m]
    gamma: float = _TABLE1['gamma']              # ratio of rotor angular momentum to lift [m]
    du_max: float = _TABLE1['du_max']            # |F_i - m g / 4| bound per rotor [N]

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'quadrotor parameter {f.name} must be finite and > 0, '
                                 f'got {value}')

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> 'QuadrotorParams':
        """Build from a dict (e.g. ROS parameters), ignoring keys that are not model parameters."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: float(v) for k, v in values.items() if k in names})

    @property
    def hover_thrust(self) -> float:
        """u_eq per rotor, m g / 4 [N]."""
        return self.mass * self.gravity / 4.0

    @property
    def thrust_max(self) -> float:
        """F_max per rotor, m g / 4 + du_max [N]."""
        return self.hover_thrust + self.du_max

    def mixer(self) -> np.ndarray:
        """Eq. (3): [T, tau_1, tau_2, tau_3] = M @ [F1, F2, F3, F4] (T along FRD z, i.e. negative
        up)."""
        L, c = self.arm_length, self.gamma
        return np.array([[-1.0, -1.0, -1.0, -1.0],
                         [0.0, -L, 0.0, L],
                         [L, 0.0, -L, 0.0],
                         [-c, c, -c, c]])


class _Backend:
    """The few operations Eq. (5) needs, for one kind of scalar (float or casadi.SX/MX)."""

    def __init__(self, sin, cos, tan, stack) -> None:
        self.sin, self.cos, self.tan, self.stack = sin, cos, tan, stack


NUMERIC = _Backend(math.sin, math.cos, math.tan, lambda items: np.array(items, dtype=float))


def casadi_backend() -> _Backend:
    """Backend for symbolic use; CasADi is imported only by the code that needs it."""
    import casadi as ca
    return _Backend(ca.sin, ca.cos, ca.tan, lambda items: ca.vertcat(*items))


def _elements(vector, size: int) -> list:
    if isinstance(vector, np.ndarray):
        return [float(e) for e in vector.reshape(-1)[:size]]
    return [vector[i] for i in range(size)]


def rotation_world_to_body(phi, theta, psi, lib: _Backend = NUMERIC) -> list[list]:
    """R(phi, theta, psi) of Eq. (2): maps NED world vectors to FRD body vectors (ZYX Euler)."""
    return _rotation(lib.cos(phi), lib.sin(phi), lib.cos(theta), lib.sin(theta), lib.cos(psi),
                     lib.sin(psi))


def _rotation(cf, sf, ct, st, cp, sp) -> list[list]:
    """R of Eq. (2) from the cosines and sines of phi, theta, psi."""
    return [[ct * cp, ct * sp, -st],
            [st * cp * sf - sp * cf, st * sp * sf + cp * cf, ct * sf],
            [st * cp * cf + sp * sf, st * sp * cf - cp * sf, ct * cf]]


def euler_rate_matrix(phi, theta, lib: _Backend = NUMERIC) -> list[list]:
    """W of Eq. (2): eta_dot = W omega. The standard ZYX matrix (sec(theta) in the last row;
    the paper prints sin(theta) there, a typo). Singular at theta = +-pi/2."""
    return _euler_rate(lib.cos(phi), lib.sin(phi), lib.tan(theta), 1.0 / lib.cos(theta))


def _euler_rate(cf, sf, tt, sec) -> list[list]:
    """W of Eq. (2) from cos phi, sin phi, tan theta and sec theta."""
    return [[1.0, sf * tt, cf * tt],
            [0.0, cf, -sf],
            [0.0, sf * sec, cf * sec]]


def state_derivative(x, thrust, params: QuadrotorParams, lib: _Backend = NUMERIC,
                     force=None, torque=None):
    """x_dot = f(x) + B u of Eq. (5), with u = rotor thrusts F1..F4 [N] (= u_eq + du).

    Optional external terms (None = exactly Eq. (5)): `force` [N] (3) in world NED, added to
    v_dot as R(phi, theta, psi) @ force / m (body FRD); `torque` [N m] (3) in body FRD, added to
    tau before J^-1.
    """
    return lib.stack(_derivative(
        _elements(x, STATE_SIZE), _elements(thrust, INPUT_SIZE), params, lib,
        None if force is None else _elements(force, 3),
        None if torque is None else _elements(torque, 3)))


def _derivative(x: list, thrust: list, params: QuadrotorParams, lib: _Backend,
                fe: Optional[list], te: Optional[list]) -> list:
    """Eq. (5) on scalars (the 12 state and 4 thrust elements): ``state_derivative``'s body,
    shared with the float RK4 of ``rk4_step``."""
    px, py, pz, vx, vy, vz, phi, theta, psi, wx, wy, wz = x
    f1, f2, f3, f4 = thrust
    m, g = params.mass, params.gravity
    L, c = params.arm_length, params.gamma
    jx, jy, jz = params.jx, params.jy, params.jz

    cf, sf, ct = lib.cos(phi), lib.sin(phi), lib.cos(theta)
    r = _rotation(cf, sf, ct, lib.sin(theta), lib.cos(psi), lib.sin(psi))
    r0, r1, r2 = r
    # p_dot = R^T v (body velocity to NED world velocity)
    pdot = [r0[0] * vx + r1[0] * vy + r2[0] * vz,
            r0[1] * vx + r1[1] * vy + r2[1] * vz,
            r0[2] * vx + r1[2] * vy + r2[2] * vz]
    # v_dot = -omega x v + g R e + e T / m, with T = -(F1 + F2 + F3 + F4) along FRD z
    thrust_acc = -(f1 + f2 + f3 + f4) / m
    vdot = [-(wy * vz - wz * vy) + g * r0[2],
            -(wz * vx - wx * vz) + g * r1[2],
            -(wx * vy - wy * vx) + g * r2[2] + thrust_acc]
    if fe is not None:
        vdot = [vdot[i] + (r[i][0] * fe[0] + r[i][1] * fe[1] + r[i][2] * fe[2]) / m
                for i in range(3)]
    w0, w1, w2 = _euler_rate(cf, sf, lib.tan(theta), 1.0 / ct)
    etadot = [w0[0] * wx + w0[1] * wy + w0[2] * wz,
              w1[0] * wx + w1[1] * wy + w1[2] * wz,
              w2[0] * wx + w2[1] * wy + w2[2] * wz]
    # omega_dot = J^-1 (-omega x J omega + tau), tau from Eq. (3)
    tau1 = L * (-f2 + f4)
    tau2 = L * (f1 - f3)
    tau3 = c * (-f1 + f2 - f3 + f4)
    if te is not None:
        tau1, tau2, tau3 = tau1 + te[0], tau2 + te[1], tau3 + te[2]
    wdot = [(-(wy * jz * wz - wz * jy * wy) + tau1) / jx,
            (-(wz * jx * wx - wx * jz * wz) + tau2) / jy,
            (-(wx * jy * wy - wy * jx * wx) + tau3) / jz]
    return pdot + vdot + etadot + wdot


def rk4_step(x, thrust, dt: float, params: QuadrotorParams, substeps: int = 1,
             lib: _Backend = NUMERIC, force=None, torque=None):
    """Advance x by dt [s] with the thrusts and the external force (world NED) and torque (body
    FRD) held (zero-order hold), `substeps` classic RK4 steps. Numerically (NUMERIC) on
    Python floats: the same IEEE operations, in the same order, as on arrays (bit for bit),
    without an array per stage (the simulator's and the headless runner's inner loop)."""
    h = dt / substeps
    if lib is NUMERIC and substeps >= 1:
        return np.array(_rk4_floats(
            _elements(x, STATE_SIZE), _elements(thrust, INPUT_SIZE), h, substeps, params,
            None if force is None else _elements(force, 3),
            None if torque is None else _elements(torque, 3)), dtype=float)
    for _ in range(substeps):
        k1 = state_derivative(x, thrust, params, lib, force, torque)
        k2 = state_derivative(x + (h / 2.0) * k1, thrust, params, lib, force, torque)
        k3 = state_derivative(x + (h / 2.0) * k2, thrust, params, lib, force, torque)
        k4 = state_derivative(x + h * k3, thrust, params, lib, force, torque)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def _rk4_floats(x: list, thrust: list, h: float, substeps: int, params: QuadrotorParams,
                fe: Optional[list], te: Optional[list]) -> list:
    """``rk4_step``'s stages on lists of floats: x + (h / 2) k1, ..., then
    x + (h / 6) (k1 + 2 k2 + 2 k3 + k4), element by element in the array code's order."""
    half, sixth = h / 2.0, h / 6.0
    for _ in range(substeps):
        k1 = _derivative(x, thrust, params, NUMERIC, fe, te)
        k2 = _derivative([a + half * b for a, b in zip(x, k1)], thrust, params, NUMERIC, fe, te)
        k3 = _derivative([a + half * b for a, b in zip(x, k2)], thrust, params, NUMERIC, fe, te)
        k4 = _derivative([a + h * b for a, b in zip(x, k3)], thrust, params, NUMERIC, fe, te)
        x = [a + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
             for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
    return x
