"""rosbag2's message definitions (the data of an MCAP Schema record), without rclpy.

What rosbag2 Jazzy (0.26.x) writes
(``rosbag2_cpp/message_definitions/local_message_definition_source.cpp``): encoding ``ros2msg``;
data = the type's ``.msg`` text verbatim, then for every dependency, depth first in sorted order
and each only once, ``"\\n"`` + a line of 80 ``=`` + ``"MSG: "`` + the dependency's name as
written in the field (``std_msgs/Header``, ``pkg/Type`` for types of the same package) +
``"\\n"`` + its text. When a ``.msg`` is missing it falls back to ``ros2idl`` (every definition,
the root too, preceded by the delimiter with ``IDL: pkg/msg/Type``); when nothing is found the
schema gets encoding ``unknown`` and no data.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from typing import Callable, Optional

SCHEMA_ENCODING_MSG = 'ros2msg'
SCHEMA_ENCODING_IDL = 'ros2idl'
SCHEMA_ENCODING_UNKNOWN = 'unknown'
DEFINITION_DELIMITER = '=' * 80 + '\n'
MAX_RECURSION_DEPTH = 50      # ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH


class DefinitionNotFoundError(LookupError):
    """No .msg (or .idl) file for a type."""


# Field types of .msg definitions ("foo_msgs/Bar" in "foo_msgs/Bar[] bar"); rosbag2's regex.
_MSG_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+', re.ASCII)
# Includes of .idl definitions ("foo_msgs/msg/Bar" in #include <foo_msgs/msg/Bar.idl>).
_IDL_INCLUDE_RE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)', re.ASCII)
_PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string'})
_ROS_NAME = '[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_NO_NAMESPACE_RE = re.compile(f'^({_ROS_NAME})/({_ROS_NAME})$')
_TYPE_WITH_NAMESPACE_RE = re.compile(f'^({_ROS_NAME})/({_ROS_NAME})/({_ROS_NAME})$')


def parse_msg_dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a .msg text, qualified with `package` when unqualified,
    sorted and unique (rosbag2 keeps them in a std::set)."""
    deps = set()
    for match in _MSG_FIELD_TYPE_RE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVE_TYPES:
            continue
        deps.add(name if '/' in name else f'{package}/{name}')
    return sorted(deps)


def parse_idl_dependencies(text: str) -> list[str]:
    return sorted({m.group(1) for m in _IDL_INCLUDE_RE.finditer(text)})


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """'pkg/Type' or 'pkg/msg/Type' -> (pkg, namespace, Type)."""
    match = _TYPE_NO_NAMESPACE_RE.match(type_name)
    if match:
        return match.group(1), 'msg', match.group(2)
    match = _TYPE_WITH_NAMESPACE_RE.match(type_name)
    if match:
        return match.group(1), match.group(2), match.group(3)
    raise ValueError(f'invalid message type name: {type_name!r}')


def _ament_share_directory(package: str) -> str:
    from ament_index_python.packages import (PackageNotFoundError,
                                             get_package_share_directory)
    try:
        return get_package_share_directory(package)
    except (PackageNotFoundError, ValueError, LookupError) as exc:
        raise DefinitionNotFoundError(package) from exc


@dataclass(frozen=True)
class MessageDefinition:
    type_name: str
    encoding: str          # ros2msg, ros2idl or unknown
    data: str              # the full concatenated definition ('' when unknown)


class MessageDefinitionSource:
    """Builds rosbag2's complete message definitions from installed .msg/.idl files.

    `share_directory(package)` returns a package's share directory (default: the ament index)
    and raises DefinitionNotFoundError (or LookupError) when there is none.
    """

    def __init__(self, share_directory: Optional[Callable[[str], str]] = None) -> None:
        self._share_directory = share_directory or _ament_share_directory
        self._texts: dict[tuple[str, str], tuple[str, list[str]]] = {}
        self._cache: dict[str, MessageDefinition] = {}

    def _load(self, type_name: str, fmt: str) -> tuple[str, list[str]]:
        key = (type_name, fmt)
        if key not in self._texts:
            package, namespace, name = split_type_name(type_name)
            try:
                share = self._share_directory(package)
            except LookupError as exc:
                raise DefinitionNotFoundError(type_name) from exc
            path = os.path.join(share, namespace, f'{name}.{fmt}')
            try:
                with open(path, encoding='utf-8', newline='') as f:
                    text = f.read()
            except OSError as exc:
                raise DefinitionNotFoundError(type_name) from exc
            deps = (parse_msg_dependencies(text, package) if fmt == 'msg'
                    else parse_idl_dependencies(text))
            self._texts[key] = (text, deps)
        return self._texts[key]

    @staticmethod
    def delimiter(type_name: str, fmt: str) -> str:
        return DEFINITION_DELIMITER + ('MSG: ' if fmt == 'msg' else 'IDL: ') + type_name + '\n'

    def _full_text(self, root: str, fmt: str) -> str:
        seen: set[str] = set()

        def append(type_name: str, depth: int) -> str:
            if depth <= 0:
                raise RecursionError(f'reached max recursion depth resolving definition of {root}')
            text, deps = self._load(type_name, fmt)
            out = [text]
            for dep in deps:
                if dep not in seen:
                    seen.add(dep)
                    out.append('\n' + self.delimiter(dep, fmt) + append(dep, depth - 1))
            return ''.join(out)

        result = append(root, MAX_RECURSION_DEPTH)
        return result if fmt == 'msg' else self.delimiter(root, fmt) + result

    def get(self, type_name: str) -> MessageDefinition:
        """The definition of `type_name` ('pkg/msg/Type') as rosbag2 stores it in a Schema."""
        if type_name not in self._cache:
            try:
                try:
                    definition = MessageDefinition(type_name, SCHEMA_ENCODING_MSG,
                                                   self._full_text(type_name, 'msg'))
                except DefinitionNotFoundError:
                    definition = MessageDefinition(type_name, SCHEMA_ENCODING_IDL,
                                                   self._full_text(type_name, 'idl'))
            except (DefinitionNotFoundError, ValueError, RecursionError):
                definition = MessageDefinition(type_name, SCHEMA_ENCODING_UNKNOWN, '')
            self._cache[type_name] = definition
        return self._cache[type_name]
