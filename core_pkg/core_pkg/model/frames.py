"""The one place where the paper's NED/FRD model frames meet the REP-103 ROS frames.

ROS interface (REP-103): world ``map`` is ENU (x east, y north, z up); body ``base_link`` is FLU
(x forward, y left, z up). Model (the paper): world NED, body FRD, ZYX Euler angles.
ENU <-> NED: swap x and y, negate z. FLU <-> FRD: negate y and z. Both maps are their own inverse.
Quaternions are (x, y, z, w), as in geometry_msgs/Quaternion.
"""
from __future__ import annotations

import math

import numpy as np

from core_pkg.model.state import EULER, POSITION, RATES, VELOCITY

# Change-of-basis matrices; each is symmetric and its own inverse.
ENU_FROM_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
FLU_FROM_FRD = np.diag([1.0, -1.0, -1.0])


_SWAP_XY = [1, 0, 2]


def ned_to_enu(v) -> np.ndarray:
    """World vector(s) (..., 3) from NED to ENU (also ENU to NED: the map is an involution)."""
    out = np.asarray(v, dtype=float)[..., _SWAP_XY]       # a new array: (y, x, z)
    out[..., 2] = -out[..., 2]
    return out


enu_to_ned = ned_to_enu


def frd_to_flu(v) -> np.ndarray:
    """Body vector(s) (..., 3) from FRD to FLU (also FLU to FRD)."""
    out = np.array(v, dtype=float)                        # a copy
    if out.shape[-1:] != (3,):
        raise IndexError(f'expected vectors of 3, got shape {out.shape}')
    out[..., 1:] = -out[..., 1:]
    return out


flu_to_frd = frd_to_flu


def euler_zyx_to_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body-to-world rotation Rz(psi) Ry(theta) Rx(phi) (the transpose of the paper's R)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([[cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
                     [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
                     [-st, ct * sf, ct * cf]])


def matrix_to_euler_zyx(r: np.ndarray) -> tuple[float, float, float]:
    """Inverse of euler_zyx_to_matrix: (phi, theta, psi) with theta in [-pi/2, pi/2]."""
    theta = -math.asin(max(-1.0, min(1.0, r[2, 0])))
    phi = math.atan2(r[2, 1], r[2, 2])
    psi = math.atan2(r[1, 0], r[0, 0])
    return phi, theta, psi


def matrix_to_quaternion(r: np.ndarray) -> np.ndarray:
    """Rotation matrix to a unit quaternion (x, y, z, w) with w >= 0 (Shepperd's method)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s]
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0.0 else q


def quaternion_to_matrix(q) -> np.ndarray:
    """Quaternion (x, y, z, w), normalised here, to a rotation matrix."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def euler_ned_frd_to_quaternion_enu_flu(phi: float, theta: float, psi: float) -> np.ndarray:
    """Model attitude (ZYX Euler of FRD in NED) to the orientation of base_link (FLU) in map
    (ENU)."""
    r_enu_flu = ENU_FROM_NED @ euler_zyx_to_matrix(phi, theta, psi) @ FLU_FROM_FRD
    return matrix_to_quaternion(r_enu_flu)


def quaternion_enu_flu_to_euler_ned_frd(q) -> tuple[float, float, float]:
    """Orientation of base_link (FLU) in map (ENU) to the model's ZYX Euler angles of FRD in NED."""
    r_ned_frd = ENU_FROM_NED @ quaternion_to_matrix(q) @ FLU_FROM_FRD
    return matrix_to_euler_zyx(r_ned_frd)


def enu_yaw_to_quaternion(yaw: float) -> np.ndarray:
    """Level attitude with heading `yaw` [rad] about ENU z (0 = facing east), as (x, y, z, w)."""
    return np.array([0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)])


def model_state_to_ros(x) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Model state (12, NED/FRD) to (position ENU, quaternion base_link in map,
    linear velocity FLU, angular velocity FLU) -- what nav_msgs/Odometry carries."""
    x = np.asarray(x, dtype=float)
    return (ned_to_enu(x[POSITION]), euler_ned_frd_to_quaternion_enu_flu(*x[EULER]),
            frd_to_flu(x[VELOCITY]), frd_to_flu(x[RATES]))


def ros_to_model_state(position_enu, quaternion_enu_flu, linear_flu, angular_flu) -> np.ndarray:
    """Inverse of model_state_to_ros: odometry quantities to the model state (12, NED/FRD)."""
    return np.concatenate([enu_to_ned(position_enu),
                           flu_to_frd(linear_flu),
                           quaternion_enu_flu_to_euler_ned_frd(quaternion_enu_flu),
                           flu_to_frd(angular_flu)])
