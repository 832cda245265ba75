"""The common `main` of our nodes: spin until Ctrl-C / SIGTERM / shutdown, then exit cleanly."""
from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException

# What a node raises while it is being built from bad parameters or files: one line, exit 1.
CONFIGURATION_ERRORS = (ValueError, OSError, ParameterException)


def run_node(factory: Callable[[], 'rclpy.node.Node'], args=None) -> None:
    """Create the node with `factory` and spin it. A configuration error (a bad parameter value
    or type, a missing file: CONFIGURATION_ERRORS raised while constructing) is printed as one
    ``[FATAL]`` line without a traceback and exits with status 1."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
        pass
    except CONFIGURATION_ERRORS as exc:
        if node is None:
            print(f'[FATAL] cannot start: {exc}', file=sys.stderr)
            code = 1
        elif rclpy.ok():
            raise
    except Exception:
        if rclpy.ok():      # a real error; during shutdown a callback may see an invalid context
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if code:
        sys.exit(code)
