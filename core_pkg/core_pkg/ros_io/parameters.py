"""A node's ROS parameters from its rclpy-free schema (``core_pkg.schema``), in one place.

``NodeParameters(node, Schema, on_change)`` declares every schema field as a parameter with a
descriptor (description with unit and allowed values, FloatingPointRange / IntegerRange where a
closed range applies, ``read_only`` unless the field is live), checks the start-up values
against the schema (a bad one raises ValueError: ``run_node`` prints one ``[FATAL]`` line and
exits 1), and keeps ``values`` (a schema instance) in step with the parameter server:

- ``ros2 param set`` (the SetParameters service) on a value the schema refuses is answered
  ``successful: false`` with the reason, and nothing changes;
- a live parameter that passes is applied: ``values`` is replaced and ``on_change(old, new,
  names)`` runs after the parameter server took the new value.
"""
from __future__ import annotations

import sys
from typing import Callable, Optional

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.parameter import Parameter

from core_pkg import schema as sch

_ARRAY_TYPES = {float: Parameter.Type.DOUBLE_ARRAY, int: Parameter.Type.INTEGER_ARRAY,
                str: Parameter.Type.STRING_ARRAY}
_INT64 = (-(2 ** 63), 2 ** 63 - 1)


def descriptor(name: str, default, spec: sch.Spec) -> ParameterDescriptor:
    """The ParameterDescriptor `ros2 param describe` shows for a schema field."""
    text = spec.description + (f' [{spec.unit}]' if spec.unit else '')
    allowed = sch.allowed_text(default, spec)
    desc = ParameterDescriptor(name=name, description=text, read_only=not spec.live,
                               additional_constraints=allowed)
    closed = spec.low is not None and not spec.low_open or spec.high is not None
    if closed and not isinstance(default, (bool, str, tuple)):
        if isinstance(default, int):
            lo = int(spec.low) if spec.low is not None and not spec.low_open else _INT64[0]
            hi = int(spec.high) if spec.high is not None else _INT64[1]
            desc.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=0)]
        else:
            lo = float(spec.low) if spec.low is not None and not spec.low_open else -float('inf')
            hi = float(spec.high) if spec.high is not None else float('inf')
            desc.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    return desc


class NodeParameters:
    """Declares, checks and keeps current the parameters of `node` described by `schema`."""

    def __init__(self, node, schema: type, on_change: Optional[Callable] = None) -> None:
        self._node, self._schema, self._on_change = node, schema, on_change
        self._names = {name for name, _d, _s in sch.specs(schema)}

        def declare(name, default, spec):
            value = list(default) if isinstance(default, tuple) else default
            if isinstance(default, tuple) and not default:
                value = _ARRAY_TYPES[spec.element or float]
            got = node.declare_parameter(name, value, descriptor(name, default, spec)).value
            return () if isinstance(default, tuple) and got is None else got
        self.values = sch.build(schema, sch.declared(schema, declare))
        self._pending = None
        node.add_on_set_parameters_callback(self._check)
        node.add_post_set_parameters_callback(self._apply)

    def _check(self, parameters) -> SetParametersResult:
        updates = {p.name: p.value for p in parameters if p.name in self._names}
        if not updates:
            return SetParametersResult(successful=True)
        fixed = sorted(set(updates) - sch.live_names(self._schema))
        if fixed:
            return SetParametersResult(successful=False, reason=(
                f"{', '.join(fixed)} cannot change while the node runs (read-only)"))
        try:
            self._pending = sch.build(self._schema, updates, base=self.values)
        except ValueError as exc:
            self._node.get_logger().warning(f'refused parameter change: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, parameters) -> None:
        names = [p.name for p in parameters if p.name in self._names]
        if not names or self._pending is None:
            return
        old, self.values, self._pending = self.values, self._pending, None
        changed = ', '.join(f'{n} = {getattr(self.values, n)!r}' for n in names)
        self._node.get_logger().info(f'parameters changed: {changed}')
        if self._on_change is not None:
            try:
                self._on_change(old, self.values, set(names))
            except Exception as exc:  # noqa: BLE001 - a failed live change must not kill the node
                print(f'{self._node.get_name()}: applying {changed} failed: {exc}', file=sys.stderr)
                self._node.get_logger().error(f'applying {changed} failed: {exc}')
