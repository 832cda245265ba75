"""Named layout of the model state x of Eq. (4), so no code indexes it by magic numbers.

x = [p (3), v (3), eta (3), omega (3)] in the model frames of ``quadrotor_model``: p in NED [m],
v in body FRD [m/s], eta = (phi, theta, psi) ZYX Euler angles [rad], omega body rates FRD [rad/s].
"""
from __future__ import annotations

STATE_SIZE = 12
INPUT_SIZE = 4

POSITION = slice(0, 3)      # p, NED [m]
VELOCITY = slice(3, 6)      # v, body FRD [m/s]
EULER = slice(6, 9)         # (phi, theta, psi) [rad]
RATES = slice(9, 12)        # omega, body FRD [rad/s]
PHI, THETA, PSI = 6, 7, 8   # the Euler angles one by one
