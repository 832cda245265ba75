"""The ``fly_to`` action (msgs_pkg/FlyTo) as a component the planner node hosts, in the style
of Aerostack2's behaviour servers: the node owns it, and it reaches the planner only through a
narrow interface (``PlannerPort``): take a goal, hold where the vehicle is, report a refusal,
the vehicle's position and the validators. Its state machine is ``flight.FlightTask``; it
follows the controller (mpc_status: GOAL_REACHED, FAILSAFE) and its timed reference
(reference_trajectory: the time remaining in the feedback). A cruise_speed is set on the
controller (its ``v_cruise``, SetParameters) before the goal is accepted.
"""
from __future__ import annotations

from typing import Optional, Protocol

import numpy as np
from geometry_msgs.msg import Point
from msgs_pkg.action import FlyTo
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.task import Future

from core_pkg.ros_io.odometry import stamp_ns
from core_pkg.ros_io.trajectory_msg import trajectory_points
from planner_pkg.flight import Ending, FlightTask, Result
from planner_pkg.goals import algorithm_refusal, goal_point
from planner_pkg.outcome import Code, Outcome

POSITION_HISTORY = 200      # odometry kept by stamp, so a controller status is judged at its step


class PlannerPort(Protocol):
    """What the server needs of the planner node."""

    active: bool
    frame_id: str

    @property
    def position(self) -> Optional[np.ndarray]: ...          # the vehicle [m, map]

    def check_goal(self, goal: np.ndarray) -> Optional[Outcome]: ...

    def take_goal(self, stamp: int, goal: np.ndarray) -> None: ...

    def hold(self, stamp: Optional[int]) -> None: ...        # publish a path of "here"

    def report(self, outcome: Outcome) -> None: ...          # a status (refusals)


class FlyToServer:
    """One FlyTo goal at a time: a new one preempts the running one."""

    def __init__(self, node, port: PlannerPort, controller: str, lockstep: bool) -> None:
        self.node, self.port, self.lockstep = node, port, lockstep
        self.controller = controller
        self.flight: Optional[FlightTask] = None     # the goal being served
        self.handle = None
        self.futures: dict = {}                      # goal handle -> Future of its Ending
        self.positions: dict[int, np.ndarray] = {}   # recent odometry by stamp [ns]
        self.trajectory: Optional[tuple[np.ndarray, np.ndarray]] = None
        # its own reentrant group: a goal's coroutine waits (for its end, or for the
        # controller's answer on the cruise speed) without holding the default group, which
        # would stop every other callback of the node
        self.group = ReentrantCallbackGroup()
        self.server = node.own(ActionServer(
            node, FlyTo, 'fly_to', execute_callback=self._execute, goal_callback=self._goal,
            handle_accepted_callback=self._accepted, cancel_callback=self._cancel,
            callback_group=self.group), lambda: self.server.destroy())
        # made now: discovered by the time a goal with a cruise_speed comes
        self.cruise_client = node.owned_client(SetParameters, f'{controller}/set_parameters',
                                               callback_group=self.group)

    @property
    def running(self) -> bool:
        return self.flight is not None and not self.flight.done

    # --- what the node tells it ------------------------------------------------------------------
    def algorithm_for(self, goal: np.ndarray) -> Optional[str]:
        """The running goal's planner_algorithm when `goal` is that goal (None: the parameter)."""
        if self.running and self.flight.goal_applied(goal):
            return self.flight.algorithm
        return None

    def remember(self, stamp: int, position: np.ndarray) -> None:
        self.positions[stamp] = position
        if len(self.positions) > POSITION_HISTORY:
            del self.positions[min(self.positions)]

    def at_step(self, stamp: int) -> None:
        """Lockstep: a cancel requested since the last step holds at this one."""
        if self.running and self.flight.cancel_requested:
            self._hold(stamp, Result.CANCELLED, 'cancelled')

    def on_outcome(self, outcome: Outcome, stamp: Optional[int]) -> None:
        """A planner result: a failed one ends the goal (hover, not the old path)."""
        if not self.running:
            return
        ending = self.flight.on_outcome(outcome.code, outcome.message, outcome.waypoints,
                                        self.port.position)
        if ending is not None:
            self.flight.ending = None
            self._hold(stamp, ending.code, ending.message)

    def on_controller(self, msg) -> None:
        """An MpcStatus: GOAL_REACHED ends the goal, FAILSAFE ends it holding."""
        if not self.running:
            return
        stamp = stamp_ns(msg.header.stamp)
        position = self.positions.get(stamp, self.port.position)
        ending = self.flight.on_controller(msg.status, msg.message, stamp, position)
        if ending is None:
            return
        if ending.code == Result.FAILSAFE:
            self.flight.ending = None
            self._hold(None, ending.code, ending.message)
        else:
            self._finish(ending)

    def on_active_goal(self, goal: np.ndarray, stamp: int) -> None:
        if self.flight is not None:
            self.flight.on_active_goal(goal, stamp)

    def on_trajectory(self, msg) -> None:
        """The controller's timed reference: the time remaining in the feedback."""
        trajectory = trajectory_points(msg)
        if trajectory is not None:
            self.trajectory = trajectory

    def preempt(self, reason: str) -> None:
        if self.running:
            self._finish(self.flight.end(Result.PREEMPTED, reason, self.port.position))

    def feedback(self) -> None:
        if not self.running or self.handle is None:
            return
        position = self.port.position
        progress = self.flight.progress(position, self.trajectory)
        here = Point() if position is None else Point(x=float(position[0]),
                                                      y=float(position[1]),
                                                      z=float(position[2]))
        self.handle.publish_feedback(FlyTo.Feedback(
            status=int(progress.phase), distance_remaining=progress.distance_remaining,
            estimated_time_remaining=progress.time_remaining, position=here))

    # --- the action ------------------------------------------------------------------------------
    def _refusal(self, goal: FlyTo.Goal) -> Optional[Outcome]:
        """Why a FlyTo goal is refused at acceptance (None: accepted)."""
        if not self.port.active:
            return Outcome(Code.INVALID_INPUT, 'fly_to refused: the planner is not active')
        point, refused = goal_point(goal.pose, self.port.frame_id, 'fly_to goal')
        if refused is None:
            refused = self.port.check_goal(point)
            if refused is not None:
                refused = Outcome(refused.code, f'fly_to refused: {refused.message}')
        if refused is None:
            refused = algorithm_refusal(goal.planner_algorithm, 'fly_to planner_algorithm')
        if refused is None and not (np.isfinite(goal.cruise_speed) and goal.cruise_speed >= 0.0):
            refused = Outcome(Code.INVALID_INPUT, f'fly_to cruise_speed {goal.cruise_speed} must '
                                                  "be >= 0 (0: the controller's v_cruise)")
        return refused

    async def _goal(self, goal: FlyTo.Goal) -> GoalResponse:
        """Accept or reject at once with the reason (log and planner_status)."""
        refused = self._refusal(goal)
        if refused is None and goal.cruise_speed > 0.0:
            refused = await self._set_cruise_speed(goal.cruise_speed)
        if refused is not None:
            self.port.report(refused)
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    async def _set_cruise_speed(self, speed: float) -> Optional[Outcome]:
        for _ in range(50):             # a controller that just started (or a loaded machine):
            # discovered within 5 s
            if self.cruise_client.service_is_ready():
                break
            await self._pause(0.1)
        if not self.cruise_client.service_is_ready():
            return Outcome(Code.INVALID_INPUT, f'fly_to cruise_speed: the controller '
                                               f'{self.controller} does not answer '
                                               '(set_parameters)')
        request = SetParameters.Request(
            parameters=[Parameter('v_cruise', value=float(speed)).to_parameter_msg()])
        answer = (await self.cruise_client.call_async(request)).results[0]
        if not answer.successful:
            return Outcome(Code.INVALID_INPUT, f'fly_to cruise_speed {speed} m/s refused by '
                                               f'{self.controller}: {answer.reason}')
        return None

    async def _pause(self, seconds: float) -> None:
        """Wait without blocking the executor (a one-shot steady timer completes a Future)."""
        done = Future()

        def fire() -> None:
            timer.cancel()
            self.node.destroy_timer(timer)
            done.set_result(True)
        timer = self.node.create_timer(seconds, fire, callback_group=self.group,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))
        await done

    def _accepted(self, handle) -> None:
        """A new goal preempts the running one, then goes to the planner like a goal_pose."""
        self.preempt('replaced by a newer fly_to goal')
        msg = handle.request.pose
        goal = np.array([msg.pose.position.x, msg.pose.position.y, msg.pose.position.z])
        self.flight = FlightTask(goal, handle.request.planner_algorithm)
        self.handle = handle
        self.futures[id(handle)] = Future()
        self.node.get_logger().info(f'fly_to {np.round(goal, 3).tolist()}')
        handle.execute()
        self.port.take_goal(stamp_ns(msg.header.stamp), goal)

    def _cancel(self, handle) -> CancelResponse:
        """Cancel: hold where the vehicle is (lockstep: at the next step processed)."""
        if handle is not self.handle or not self.running:
            return CancelResponse.REJECT
        self.flight.cancel_requested = True
        if not self.lockstep:
            self._hold(None, Result.CANCELLED, 'cancelled')
        return CancelResponse.ACCEPT

    async def _execute(self, handle) -> FlyTo.Result:
        """Waits (without blocking the executor) for the goal's Ending."""
        ending: Ending = await self.futures[id(handle)]
        del self.futures[id(handle)]
        if ending.code == Result.REACHED:
            handle.succeed()
        elif ending.code == Result.CANCELLED and handle.is_cancel_requested:
            handle.canceled()
        else:
            handle.abort()
        return FlyTo.Result(code=int(ending.code), message=ending.message,
                            position_error=ending.position_error)

    def _finish(self, ending: Optional[Ending]) -> None:
        if ending is None or self.handle is None:
            return
        self.node.get_logger().info(f'fly_to ended: {ending.code.name} ({ending.message}), '
                                    f'{ending.position_error:.2f} m from the goal')
        future = self.futures.get(id(self.handle))
        if future is not None and not future.done():
            future.set_result(ending)

    def _hold(self, stamp: Optional[int], code: Result, message: str) -> None:
        """End the goal with `code` and hover where the vehicle is (a path of that point: the
        controller takes it up like any path, in lockstep at the next step)."""
        self.port.hold(stamp)
        self._finish(self.flight.end(code, message, self.port.position))
