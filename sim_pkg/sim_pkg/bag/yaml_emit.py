"""The YAML that yaml-cpp's ``YAML::Dump`` writes (rosbag2 writes its metadata and QoS with it),
so that our files match rosbag2's byte for byte; reading goes through PyYAML."""
from __future__ import annotations

import re

_PLAIN_UNSAFE_START = set('-?:,[]{}#&*!|>\'"%@`')
_RESOLVES_TO_OTHER = re.compile(
    r'^(?:~|null|Null|NULL|true|True|TRUE|false|False|FALSE|yes|Yes|YES|no|No|NO|on|On|ON|off|'
    r'Off|OFF|y|Y|n|N|[-+]?(?:\d[\d_]*)?\.?\d[\d_]*(?:[eE][-+]?\d+)?|[-+]?\.(?:inf|Inf|INF)|'
    r'\.(?:nan|NaN|NAN)|0x[0-9a-fA-F]+|0o[0-7]+)$')


def _scalar(value) -> str:
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if (text == '' or text[0] in _PLAIN_UNSAFE_START or text != text.strip()
            or ': ' in text or ' #' in text or text.endswith(':') or '\n' in text
            or '\t' in text or _RESOLVES_TO_OTHER.match(text) or not text.isprintable()):
        escaped = (text.replace('\\', '\\\\').replace('"', '\\"').replace('\n', '\\n')
                   .replace('\t', '\\t'))
        return f'"{escaped}"'
    return text


def _emit(value, indent: int, lines: list[str], prefix: str) -> None:
    """Append `value` as block YAML; `prefix` is what precedes it on its first line."""
    pad = ' ' * indent
    if isinstance(value, dict) and value:
        first = True
        for key, item in value.items():
            head = (prefix if first else pad) + f'{_scalar(key)}:'
            first = False
            if isinstance(item, dict) and item:
                lines.append(head)
                _emit(item, indent + 2, lines, ' ' * (indent + 2))
            elif isinstance(item, list) and item:
                lines.append(head)
                _emit(item, indent + 2, lines, ' ' * (indent + 2))
            else:
                lines.append(head + ' ' + _inline(item))
    elif isinstance(value, list) and value:
        for i, item in enumerate(value):
            head = (prefix if i == 0 else pad) + '- '
            if isinstance(item, (dict, list)) and item:
                _emit(item, indent + 2, lines, head)
            else:
                lines.append(head + _inline(item))
    else:
        lines.append(prefix + _inline(value))


def _inline(value) -> str:
    if isinstance(value, dict):
        return '{}'
    if isinstance(value, list):
        return '[]'
    return _scalar(value)


def emit_yaml(value) -> str:
    """Block-style YAML as yaml-cpp's emitter writes it (2-space indent, sequences indented under
    their key, `~` for null, `""` for empty strings, no trailing newline)."""
    lines: list[str] = []
    _emit(value, 0, lines, '')
    return '\n'.join(lines)
