"""The common `main` of our nodes: spin until Ctrl-C / SIGTERM / shutdown, then exit cleanly.

SIGINT and SIGTERM set a flag (``stop``) instead of rclpy's handlers shutting the context down
under running callbacks: the loop stops spinning, the node is destroyed, then the context is
shut down, so no callback ever runs on an invalid context (no "[FATAL] Exception in 'timers'
callback ... publisher's context is invalid" at a Ctrl-C).

The executor is rclpy's EventsExecutor (C++, event queue): a lockstep step is a chain of DDS
hops through four processes, and the SingleThreadedExecutor rebuilds its wait set from every
entity of the node in Python at each wake-up (the largest share of the recorder's CPU and a
large one of the others', tools/benchmark_closed_loop.py). ``ROS_IO_EXECUTOR=single`` selects
the SingleThreadedExecutor (A/B comparisons, or an rclpy without the EventsExecutor). Results
do not depend on it: lockstep is ordered by stamps, not by the order callbacks run in.

rclpy 7.1's EventsExecutor fires no timer in ``spin()`` or an unbounded ``spin_once()``, and
cannot call a subscription callback that takes a MessageInfo: we spin it in ``spin_once`` with
a bounded timeout (SPIN_TIMEOUT), and no callback of a node run here takes a MessageInfo (the
recorder, which needs it, keeps its own SingleThreadedExecutor).
"""
from __future__ import annotations

import os
import sys
import time
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerOptions

from core_pkg.ros_io.stop import install_stop_handlers

# What a node raises while it is being built from bad parameters or files: one line, exit 1.
CONFIGURATION_ERRORS = (ValueError, OSError, ParameterException)
RCLError = _rclpy.RCLError     # what rcl raises (rclpy exports no name for it)
SPIN_TIMEOUT = 0.1     # s (wall): bound of one wait (module docstring); events end it at once
SHUTDOWN_GRACE = 1.0   # s (wall): how long an error in spin may precede the context going down


def make_executor(events: bool = True) -> Executor:
    """The executor our processes spin (module docstring); `events` False: the
    SingleThreadedExecutor, for a node that needs what rclpy 7.1's EventsExecutor lacks
    (guard conditions; the planner's action server and its coroutines)."""
    if not events or os.environ.get('ROS_IO_EXECUTOR', 'events') == 'single':
        return SingleThreadedExecutor()
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:      # an rclpy before Jazzy's
        return SingleThreadedExecutor()
    return EventsExecutor()


def run_node(factory: Callable[[], 'rclpy.node.Node'], args=None, events: bool = True) -> None:
    """Create the node with `factory` and spin it. A configuration error (a bad parameter value
    or type, a missing file: CONFIGURATION_ERRORS raised while constructing) is printed as one
    ``[FATAL]`` line without a traceback and exits with status 1. `events`: see
    `make_executor`."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    code = 0
    try:
        node = factory()           # a Ctrl-C while it builds: KeyboardInterrupt, as in Python
        stop = install_stop_handlers()
        executor = make_executor(events)
        executor.add_node(node)
        while rclpy.ok() and not stop.is_set():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
        pass
    except CONFIGURATION_ERRORS as exc:
        if node is None:
            print(f'[FATAL] cannot start: {exc}', file=sys.stderr)
            code = 1
        elif rclpy.ok():
            raise
    except Exception:
        if not shutting_down():     # a real error, not a callback caught by SIGINT / SIGTERM
            raise
    finally:
        if node is not None:
            node.destroy_node()
        _shutdown()
    if code:
        sys.exit(code)


def shutting_down(grace: float = SHUTDOWN_GRACE) -> bool:
    """True when the context is, or within `grace` s goes, down: an error raised in spin while
    the SIGINT / SIGTERM handler shuts the context down belongs to the shutdown, not to the
    node (the EventsExecutor has raised 'Unable to convert call argument' a moment before
    rclpy.ok() turned false, with a profiler attached). A real error is raised `grace` later."""
    end = time.monotonic() + grace
    while rclpy.ok():
        if time.monotonic() >= end:
            return False
        time.sleep(0.01)
    return True


def _shutdown() -> None:
    """rclpy.try_shutdown, also when the SIGINT handler shut the context down between its check
    and its call (seen with the EventsExecutor: RCLError 'rcl_shutdown already called')."""
    try:
        rclpy.try_shutdown()
    except RCLError:
        if rclpy.ok():
            raise
