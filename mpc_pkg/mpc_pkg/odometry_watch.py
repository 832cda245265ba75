"""What the NMPC node knows of its odometry and IMU between steps (no rclpy): the newest of
each and when it came (node clock, ns), the IMU sample the odometry-loss failsafe may use, and
the watchdog's verdict (``mpc_pkg/README.md``): STALE_INPUT before the first odometry (no
command: the simulator waits for our first one); inactive: NO_REFERENCE; with use_sim_time and
no lockstep_sync (one solve per odometry: nothing runs a step when it stops) odometry older than
odom_timeout gets a hover command; in real time and in lockstep the control step itself runs
the failsafe (``ControlLoop.step_lost``). Each loss is said once, until the odometry is back."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from mpc_pkg.disturbance_estimator import ImuSample
from mpc_pkg.nmpc_config import NmpcStatus


@dataclass(frozen=True)
class Idle:
    """A status without a solve, whether hover is commanded, and what to log ('' : nothing)."""

    status: int
    message: str
    hover: bool = False
    info: str = ''
    warn: str = ''


class OdometryWatch:
    """The newest odometry (``OdometryState``) and IMU sample, and the losses reported."""

    def __init__(self) -> None:
        self.odom = None
        self.received_ns: Optional[int] = None         # node clock at the last odometry
        self.imu: Optional[ImuSample] = None
        self.imu_ns: Optional[int] = None              # stamp of the newest imu received
        self.imu_received_ns: Optional[int] = None     # node clock when it came
        self.stale_reported = False
        self.waiting_reported = False

    def take_odom(self, odom, now_ns: int) -> bool:
        """The newest odometry; True when it ends a loss that was reported."""
        back, self.stale_reported = self.stale_reported, False
        self.odom, self.received_ns = odom, now_ns
        return back

    def take_imu(self, sample: ImuSample, stamp: int, now_ns: int) -> None:
        self.imu, self.imu_ns, self.imu_received_ns = sample, stamp, now_ns

    def odom_age(self, now_ns: int) -> float:
        """Seconds since the newest odometry came."""
        return (now_ns - self.received_ns) * 1e-9

    def fresh_imu(self, now_ns: int, lockstep: bool, timeout: float) -> Optional[ImuSample]:
        """The IMU sample of this step (lockstep: the gate waited for the one sim_status names)
        or, otherwise, one younger than `timeout` [s]; None without."""
        if self.imu is None:
            return None
        if lockstep or (now_ns - self.imu_received_ns) * 1e-9 < timeout:
            return self.imu
        return None

    def first_loss(self) -> bool:
        """True the first time a loss is reported since the odometry was last taken."""
        first, self.stale_reported = not self.stale_reported, True
        return first

    def watchdog(self, now_ns: int, commanding: bool, hover_on_loss: bool,
                 timeout: float) -> Optional[Idle]:
        """The status between steps (module docstring), None when the steps report."""
        if self.odom is None:
            said, self.waiting_reported = self.waiting_reported, True
            return Idle(NmpcStatus.STALE_INPUT, 'waiting for odometry',
                        info='' if said else 'waiting for odometry')
        if not commanding:
            # configured, never activated: no commands, but a status (lifecycle)
            return Idle(NmpcStatus.NO_REFERENCE, 'inactive (lifecycle): no commands')
        waited = self.odom_age(now_ns)
        if waited < timeout or not hover_on_loss:
            return None
        warn = (f'no odometry for {waited:.2f} s: STALE_INPUT, commanding hover'
                if self.first_loss() else '')
        return Idle(NmpcStatus.STALE_INPUT, f'no odometry for {waited:.1f} s: hover command',
                    hover=True, warn=warn)
