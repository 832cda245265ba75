"""Start our executables as `ros2 run PKG EXE` would, and talk to them from the test process.

`ros2 run` resolves `<prefix>/lib/<pkg>/<exe>` through the ament index; we do the same, so the
tests exercise the colcon install tree, not the source tree.
"""
from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

from ament_index_python.packages import get_package_prefix


def executable(package: str, name: str) -> Path:
    path = Path(get_package_prefix(package)) / 'lib' / package / name
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f'{package}/{name} is not installed at {path} (colcon build?)')
    return path


class RosProcess:
    """One node process; output goes to a log file that is shown when a test fails."""

    def __init__(self, package: str, name: str, log_dir: Path, args=(), params: dict | None = None,
                 params_file: Path | list[Path] | None = None,
                 ros_args: list[str] | None = None,
                 prefix: list[str] | None = None) -> None:
        """`prefix` goes before the command, e.g. `ip netns exec HOST` (tools/netns.py)."""
        args = [*(prefix or []), str(executable(package, name))] + [str(a) for a in args] + \
            ['--ros-args']
        files = [] if params_file is None else (
            params_file if isinstance(params_file, (list, tuple)) else [params_file])
        for f in files:                         # later files override earlier ones
            args += ['--params-file', str(f)]
        for key, value in (params or {}).items():
            args += ['-p', f'{key}:={_param_text(value)}']
        args += ros_args or []
        self.name = name
        self.log_path = Path(log_dir) / f'{name}_{time.monotonic_ns()}.log'
        self._log = open(self.log_path, 'w')
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def stop(self, sig=signal.SIGINT, timeout: float = 10.0) -> tuple[int, float]:
        """SIGINT (as Ctrl-C would) or `sig`; returns (exit code, seconds it took to exit)."""
        t0 = time.monotonic()
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return self.proc.returncode, time.monotonic() - t0

    def wait(self, timeout: float) -> int:
        """Wait for the process to exit by itself; returns its exit code."""
        code = self.proc.wait(timeout)
        self._log.close()
        return code


def launch(spec, log_dir: Path, args=(), prefix: list[str] | None = None) -> RosProcess:
    """Start the node of a sim_pkg.stack.NodeSpec (its files, parameters, remaps and namespace)
    as `ros2 run` would; `args` go before --ros-args (bag_record's folder)."""
    return RosProcess(spec.package, spec.executable, log_dir, args=args, params=dict(spec.params),
                      params_file=list(spec.params_files), ros_args=spec.ros_args(), prefix=prefix)


def _param_text(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(_param_text(v) for v in value) + ']'
    if isinstance(value, float):
        return repr(value)
    return str(value)


def set_parameters(node, target: str, values: dict, timeout: float = 10.0) -> list:
    """Set parameters of the node `target` (its fully qualified name, e.g. '/drone1/quadrotor_sim')
    through its SetParameters service, as `ros2 param set` does; returns the service's results
    (rcl_interfaces/SetParametersResult: successful, reason), one per parameter."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    client = node.create_client(SetParameters, f'{target}/set_parameters')
    try:
        if not spin_until(node, client.service_is_ready, timeout):
            raise TimeoutError(f'{target}/set_parameters is not available')
        request = SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        future = client.call_async(request)
        if not spin_until(node, future.done, timeout):
            raise TimeoutError(f'{target}/set_parameters did not answer')
        return list(future.result().results)
    finally:
        node.destroy_client(client)


def subscribed(node, topic: str, node_name: str) -> bool:
    """The graph shows a subscription of the node called `node_name` on `topic`."""
    return any(i.node_name == node_name for i in node.get_subscriptions_info_by_topic(topic))


def publishes(node, topic: str, node_name: str) -> bool:
    """The graph shows a publisher of the node called `node_name` on `topic` (e.g. a node whose
    publishers are made once it is ready)."""
    return any(i.node_name == node_name for i in node.get_publishers_info_by_topic(topic))


def spin_until(node, condition, timeout: float) -> bool:
    """Spin `node` until condition() is true or `timeout` wall seconds passed."""
    import rclpy
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        rclpy.spin_once(node, timeout_sec=0.02)
    return condition()


# [s] (wall) a lifecycle request unanswered this long is looked after: rmw_fastrtps drops the
# answer to a client whose reply reader the server has not discovered yet (it waits 100 ms,
# "failed to send response (timeout)"), which a new client on a loaded machine can be
RESEND = 2.0


def change_state(node, target: str, transition: str, timeout: float = 60.0) -> bool:
    """Trigger the lifecycle transition `transition` ('configure', 'activate', 'deactivate',
    'cleanup', 'shutdown') of the node `target` (fully qualified name) through its
    lifecycle_msgs/ChangeState service, as `ros2 lifecycle set TARGET TRANSITION` does;
    returns the service's `success`. A transition is not idempotent, so an unanswered request
    (RESEND) is not sent again: the node's state says whether it was made."""
    from core_pkg.lifecycle import TRANSITIONS
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    ids = {'configure': Transition.TRANSITION_CONFIGURE,
           'activate': Transition.TRANSITION_ACTIVATE,
           'deactivate': Transition.TRANSITION_DEACTIVATE,
           'cleanup': Transition.TRANSITION_CLEANUP}
    if transition == 'shutdown':
        # the shutdown transition's id depends on the state: ask by label
        request = ChangeState.Request(transition=Transition(label='shutdown'))
    else:
        request = ChangeState.Request(transition=Transition(id=ids[transition]))
    goal = TRANSITIONS[transition][1]
    client = node.create_client(ChangeState, f'{target}/change_state')
    try:
        if not spin_until(node, client.service_is_ready, timeout):
            raise TimeoutError(f'{target}/change_state is not available')
        before = get_state(node, target, timeout)
        deadline = time.monotonic() + timeout
        future = client.call_async(request)
        while not spin_until(node, future.done, min(RESEND, deadline - time.monotonic())):
            if before != goal and get_state(node, target, timeout) == goal:
                return True                   # made, its answer lost
            if time.monotonic() >= deadline:
                raise TimeoutError(f'{target}/change_state did not answer ({transition})')
        return bool(future.result().success)
    finally:
        node.destroy_client(client)


def get_state(node, target: str, timeout: float = 10.0) -> str:
    """The lifecycle state label of `target` ('unconfigured', 'inactive', 'active',
    'finalized'), from its lifecycle_msgs/GetState service (`ros2 lifecycle get`); the request
    is sent again every RESEND s until one is answered."""
    from lifecycle_msgs.srv import GetState
    client = node.create_client(GetState, f'{target}/get_state')
    try:
        if not spin_until(node, client.service_is_ready, timeout):
            raise TimeoutError(f'{target}/get_state is not available')
        deadline = time.monotonic() + timeout
        futures = []
        while time.monotonic() < deadline:
            futures.append(client.call_async(GetState.Request()))
            if spin_until(node, lambda: any(f.done() for f in futures),
                          min(RESEND, deadline - time.monotonic())):
                return next(f for f in futures if f.done()).result().current_state.label
        raise TimeoutError(f'{target}/get_state did not answer')
    finally:
        node.destroy_client(client)


def bring_up(node, targets: list[str], timeout: float = 600.0) -> None:
    """What Nav2's lifecycle manager does (core_pkg.lifecycle.bring_up_order): configure every
    node of `targets` in order, then activate them in order; a RuntimeError names the node whose
    transition failed."""
    from core_pkg.lifecycle import bring_up_order
    for target, transition in bring_up_order(targets):
        if not change_state(node, target, transition, timeout):
            raise RuntimeError(f'{target}: lifecycle {transition} failed')


NMPC_SIM_TIME = {'use_sim_time': True}      # the NMPC's parameters in a lockstep stack


def lockstep_stack(procs, goal, world: str = 'paper_obstacles', paused: bool = False) -> tuple:
    """The simulator (lockstep, `world`, `paused` or not), the planner (the goal parameter `goal`
    [m, map]) and the NMPC on simulated time, started with the `procs` fixture: (sim, planner,
    nmpc)."""
    sim = procs('sim_pkg', 'quadrotor_sim', params={'world': world, 'clock_mode': 'lockstep',
                                                    'paused': paused})
    planner = procs('planner_pkg', 'hlt_planner', params={
        'use_sim_time': True, 'use_goal_param': True, 'goal': list(goal)})
    return sim, planner, procs('mpc_pkg', 'nmpc_controller', params=NMPC_SIM_TIME)


def odom_position(msg):
    """The position [m, map] of a nav_msgs/Odometry, as an array."""
    import numpy as np
    p = msg.pose.pose.position
    return np.array([p.x, p.y, p.z])
