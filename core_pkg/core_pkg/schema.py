"""Parameter schemas of the nodes, without rclpy: a parameter is written once.

A node's schema is a frozen dataclass whose fields are made with ``param()``: the default, the
unit, the allowed range or choices, a description and whether the value may change while the
node runs (``live``). From it ``core_pkg.ros_io.parameters`` declares the ROS parameters (with
ranges, ``read_only`` and the description), refuses bad values at start-up and at run time, and
applies live changes; the package README's table is generated from it (``markdown_table``) and
the config YAML files are checked against it (the tests). An instance of the dataclass is the
node's current set of values, handed to the rclpy-free cores.

A schema may define ``consistency(values: dict) -> list[str]`` for rules between parameters
(e.g. bounds_min below bounds_max); each string is a reason to refuse.
"""
from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any, Callable, Iterable

from core_pkg.model.quadrotor_model import QuadrotorParams


@dataclass(frozen=True)
class Spec:
    """What a parameter may be, besides its type (the type of its default)."""

    description: str
    unit: str = ''                 # SI unit, '' for none
    low: float | None = None       # lower bound (inclusive, or exclusive with low_open)
    high: float | None = None      # upper bound, inclusive
    low_open: bool = False         # low itself is not allowed (e.g. dt > 0)
    choices: tuple = ()            # allowed values of a string parameter
    live: bool = False             # may change at run time (else read-only once declared)
    size: int | None = None        # arrays: required number of elements
    element: type | None = None    # arrays: element type (float, int or str)


def param(default: Any, description: str, unit: str = '', *, low: float | None = None,
          high: float | None = None, low_open: bool = False, choices: Iterable = (),
          live: bool = False, size: int | None = None, element: type | None = None):
    """A dataclass field that is a node parameter (see the module docstring)."""
    if isinstance(default, list):
        default = tuple(default)
    if isinstance(default, tuple) and element is None:
        element = type(default[0]) if default else float
    spec = Spec(description, unit, low, high, low_open, tuple(choices), live,
                size, element)
    return field(default=default, metadata={'spec': spec})


def specs(schema) -> list[tuple[str, Any, Spec]]:
    """(name, default, spec) of every parameter of a schema class or instance, in field order."""
    out = []
    for f in fields(schema):
        if 'spec' in f.metadata:
            default = f.default if f.default is not MISSING else f.default_factory()
            out.append((f.name, default, f.metadata['spec']))
    return out


def _kind(default: Any) -> type:
    if isinstance(default, bool):
        return bool
    for t in (int, float, str, tuple):
        if isinstance(default, t):
            return t
    raise TypeError(f'unsupported parameter default {default!r}')


def _number_errors(name: str, value: Any, spec: Spec) -> list[str]:
    if not math.isfinite(value):
        return [f'{name} must be finite, got {value}']
    if spec.low is not None and (value < spec.low or (spec.low_open and value == spec.low)):
        return [f"{name} must be {'>' if spec.low_open else '>='} {spec.low}, got {value}"]
    if spec.high is not None and value > spec.high:
        return [f'{name} must be <= {spec.high}, got {value}']
    return []


def value_errors(name: str, value: Any, default: Any, spec: Spec) -> list[str]:
    """Why `value` is not allowed for this parameter ([] when it is)."""
    kind = _kind(default)
    if kind is bool:
        return [] if isinstance(value, bool) else [f'{name} must be true or false, got {value!r}']
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            return [f'{name} must be an integer, got {value!r}']
        return _number_errors(name, value, spec)
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return [f'{name} must be a number, got {value!r}']
        return _number_errors(name, float(value), spec)
    if kind is str:
        if not isinstance(value, str):
            return [f'{name} must be a string, got {value!r}']
        if spec.choices and value not in spec.choices:
            return [f"{name} must be one of {', '.join(spec.choices)}; got '{value}'"]
        return []
    items = list(value) if isinstance(value, (list, tuple)) else None
    if items is None:
        return [f'{name} must be a list, got {value!r}']
    if spec.size is not None and len(items) != spec.size:
        return [f'{name} must have {spec.size} elements, got {len(items)}']
    errors = []
    for i, item in enumerate(items):
        if spec.element is str:
            if not isinstance(item, str):
                errors.append(f'{name}[{i}] must be a string, got {item!r}')
        elif isinstance(item, bool) or not isinstance(item, (int, float)):
            errors.append(f'{name}[{i}] must be a number, got {item!r}')
        else:
            errors += _number_errors(f'{name}[{i}]', float(item), spec)
    return errors


def errors(schema, values: dict) -> list[str]:
    """Every reason to refuse `values` (a full or partial dict by name) for this schema."""
    out = []
    merged = as_dict(schema) if not isinstance(schema, type) else defaults(schema)
    merged.update(values)
    for name, default, spec in specs(schema):
        if name in values:
            out += value_errors(name, values[name], default, spec)
    check = getattr(schema, 'consistency', None)
    if not out and check is not None:
        out += list(check(merged))
    return out


def _convert(value: Any, default: Any, spec: Spec) -> Any:
    kind = _kind(default)
    if kind is float:
        return float(value)
    if kind is tuple:
        return tuple(spec.element(v) for v in value)
    return value


def build(schema, values: dict, base=None):
    """An instance of the schema class from `values` (by name; missing ones keep the defaults,
    or those of `base`); raises ValueError with every reason when a value is not allowed."""
    problems = errors(base if base is not None else schema, values)
    if problems:
        raise ValueError('; '.join(problems))
    converted = {name: _convert(values[name], default, spec)
                 for name, default, spec in specs(schema) if name in values}
    return replace(base, **converted) if base is not None else schema(**converted)


def _typed(value, default):
    """A profile's value as the type of the schema's default (ROS types are strict)."""
    if isinstance(default, tuple):
        return tuple(value)
    return float(value) if isinstance(default, float) else value


def declared(schema, declare: Callable[[str, Any, Spec], Any]) -> dict:
    """The values of every field, in declaration order: ``declare(name, default, spec)`` gives
    a field's value (the node: its ROS parameter; the headless runner: the value given, else
    the default). A schema's ``defaults_after(name, value)`` may give the defaults of the fields
    declared after `name` (a named profile); a value given explicitly still wins."""
    raw, profile = {}, {}
    defaults_after = getattr(schema, 'defaults_after', None)
    for name, default, spec in specs(schema):
        raw[name] = declare(name, _typed(profile.get(name, default), default), spec)
        if defaults_after is not None:
            profile.update(defaults_after(name, raw[name]))
    return raw


def build_given(schema, given: dict):
    """The instance a node with these parameters given (``-p`` / a file) would hold: the
    others at their defaults, profiles applied (``declared``)."""
    return build(schema, declared(schema, lambda name, default, _spec: given.get(name,
                                                                                 default)))


def defaults(schema) -> dict:
    return {name: default for name, default, _spec in specs(schema)}


def as_dict(values) -> dict:
    """The parameter values of a schema instance, by name."""
    return {name: getattr(values, name) for name, _default, _spec in specs(values)}


def live_names(schema) -> set[str]:
    return {name for name, _default, spec in specs(schema) if spec.live}


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, tuple):
        return '[' + ', '.join(_text(v) for v in value) + ']'
    if isinstance(value, str):
        return f"'{value}'"
    return repr(value)


def allowed_text(default: Any, spec: Spec) -> str:
    """The allowed values in words, e.g. '> 0', '0 .. 10', 'hlt_star, a_star'."""
    if spec.choices:
        return ', '.join(spec.choices)
    parts = []
    if spec.size is not None:
        parts.append(f'{spec.size} values')
    if spec.low is not None and spec.high is not None and not spec.low_open:
        parts.append(f'{spec.low:g} .. {spec.high:g}')
    else:
        if spec.low is not None:
            parts.append(f"{'>' if spec.low_open else '>='} {spec.low:g}")
        if spec.high is not None:
            parts.append(f'<= {spec.high:g}')
    return ', '.join(parts)


def markdown_table(schema) -> str:
    """The README table of a schema: name, default, unit, allowed values, live, meaning."""
    rows = ['| name | default | unit | allowed | live | meaning |',
            '|---|---|---|---|---|---|']
    for name, default, spec in specs(schema):
        allowed = allowed_text(default, spec)
        rows.append(f'| `{name}` | `{_text(default)}` | {spec.unit} | {allowed} '
                    f"| {'yes' if spec.live else ''} | {spec.description} |")
    return '\n'.join(rows)


def table_pattern(node: str):
    """The README section that holds a node's parameter table (between its two markers)."""
    import re
    return re.compile(rf'(<!-- parameters: {node} -->\n)(.*?)(\n<!-- /parameters -->)', re.S)


def readme_differences(schema, readme_text: str, node: str) -> list[str]:
    """Why a README's parameter table of `node` is not `markdown_table(schema)` ([] if it is)."""
    found = table_pattern(node).search(readme_text)
    if not found:
        return [f'no <!-- parameters: {node} --> ... <!-- /parameters --> markers']
    return [] if found.group(2) == markdown_table(schema) else [
        f'the {node} table differs from markdown_table({schema.__name__}) '
        '(python tools/param_tables.py rewrites it)']


def yaml_differences(schema, yaml_text: str, node: str, elsewhere: tuple = ()) -> list[str]:
    """Why a node's parameter YAML is not exactly the schema's defaults ([] if it is); the
    fields of the schemas in `elsewhere` live in another file (e.g. ModelParameters)."""
    import yaml
    values = yaml.safe_load(yaml_text)[f'/**/{node}']['ros__parameters']
    skip = {name for other in elsewhere for name in defaults(other)}
    wanted = {k: v for k, v in defaults(schema).items() if k not in skip}
    out = [f'{k} is not a parameter here' for k in sorted(set(values) - set(wanted))]
    out += [f'{k} is missing' for k in sorted(set(wanted) - set(values))]
    for name, default in wanted.items():
        if name in values:
            value = tuple(values[name]) if isinstance(values[name], list) else values[name]
            if value != default or type(value) is not type(default):
                out.append(f'{name}: {values[name]!r} is not the default {default!r}')
    return out


@dataclass(frozen=True)
class ModelParameters:
    """The paper's Table 1, as parameters of every node that models the vehicle (simulator,
    NMPC); defaults from core_pkg/model/quadrotor_model.yaml."""

    mass: float = param(QuadrotorParams.mass, 'vehicle mass m', 'kg', low=0.0, low_open=True)
    gravity: float = param(QuadrotorParams.gravity, 'gravitational acceleration g', 'm/s^2',
                           low=0.0, low_open=True)
    jx: float = param(QuadrotorParams.jx, 'moment of inertia J_x', 'kg m^2', low=0.0,
                      low_open=True)
    jy: float = param(QuadrotorParams.jy, 'moment of inertia J_y', 'kg m^2', low=0.0,
                      low_open=True)
    jz: float = param(QuadrotorParams.jz, 'moment of inertia J_z', 'kg m^2', low=0.0,
                      low_open=True)
    arm_length: float = param(QuadrotorParams.arm_length, 'distance L from centre to rotor', 'm',
                              low=0.0, low_open=True)
    gamma: float = param(QuadrotorParams.gamma, 'ratio of rotor angular momentum to lift',
                         'm', low=0.0, low_open=True)
    du_max: float = param(QuadrotorParams.du_max, 'thrust bound per rotor about hover (Table 1): '
                          'F_i within m g / 4 +- du_max', 'N', low=0.0, low_open=True)

    def quadrotor(self) -> QuadrotorParams:
        """The model parameters as the model takes them."""
        return QuadrotorParams(**{f.name: getattr(self, f.name) for f in fields(QuadrotorParams)})
