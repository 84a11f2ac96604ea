"""Message definitions and type hashes of ROS 2 interface types, as rosbag2 writes them.

A bag channel's schema (encoding ``ros2msg``) holds the complete message definition: the
``.msg`` text of the type followed by the text of every type it depends on, each after a
line of 80 ``=`` and a line ``MSG: pkg/Type`` (rosbag2's ``LocalMessageDefinitionSource``;
the ``ros2msg`` encoding of rosbag2's ``docs/message_definition_encoding.md``). The
channel's ``topic_type_hash`` is the ``RIHS01_...`` hash of the type description.

Both come from the installed interface packages (``share/<pkg>/msg/<Type>.msg`` and
``.json``), found on ``AMENT_PREFIX_PATH``, next to the package's Python module (ROS 2
wheels in a virtualenv) or under the Python prefix. Nothing here imports a ROS package: a
package that cannot be imported is simply not looked for next to its module.
"""
from __future__ import annotations

import importlib.util
import json
import os
import re
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any

DELIMITER = '=' * 80 + '\n'

_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset({'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8',
                         'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string',
                         'wstring'})
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_NAME = re.compile(rf'^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$')
_HEADER_FIELD = re.compile(r'^\s*std_msgs/(?:msg/)?Header\s+\w+', re.MULTILINE)


class DefinitionNotFoundError(LookupError):
    """No installed ``.msg`` file for a message type."""


def _prefixes(package: str) -> list[Path]:
    """Install prefixes that may hold ``share/<package>``, most specific first."""
    found: list[Path] = []
    for entry in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if entry:
            found.append(Path(entry))
    try:
        spec = importlib.util.find_spec(package) if package.isidentifier() else None
    except (ImportError, ValueError):  # not importable here: look on the other prefixes
        spec = None
    if spec is not None and spec.origin:
        # <prefix>/lib/pythonX.Y/site-packages/<package>/__init__.py
        parents = Path(spec.origin).resolve().parents
        if len(parents) > 4:
            found.append(parents[4])
    found.append(Path(sys.prefix))
    return found


def _split_type(name: str) -> tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` as (package, namespace, type)."""
    match = _TYPE_NAME.match(name)
    if not match:
        raise ValueError(f'not a ROS interface type name: {name!r}')
    package, namespace, type_ = match.groups()
    return package, namespace or 'msg', type_


@lru_cache(maxsize=256)
def _interface_file(name: str, extension: str) -> Path:
    package, namespace, type_ = _split_type(name)
    for prefix in _prefixes(package):
        candidate = prefix / 'share' / package / namespace / f'{type_}{extension}'
        if candidate.is_file():
            return candidate
    raise DefinitionNotFoundError(f'no {namespace}/{type_}{extension} of package {package!r} '
                                  f'found (AMENT_PREFIX_PATH, {sys.prefix})')


@lru_cache(maxsize=256)
def _msg_spec(name: str) -> tuple[str, tuple[str, ...]]:
    """Return the ``.msg`` text of a type and its dependencies as rosbag2 parses them."""
    package = _split_type(name)[0]
    text = _interface_file(name, '.msg').read_text(encoding='utf-8')
    deps = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        deps.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return text, tuple(sorted(deps))


@lru_cache(maxsize=128)
def message_definition(name: str) -> str:
    r"""Return the complete ``ros2msg`` definition of ``name`` (e.g. ``std_msgs/msg/String``).

    Same text as rosbag2's ``LocalMessageDefinitionSource::get_full_text``: the type's
    ``.msg`` file, then each dependency (depth first, in sorted order, each once) after
    ``\n`` + 80 ``=`` + ``\nMSG: <dependency as written>\n``.
    """
    seen: set[str] = set()

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f'message definition of {name} nests too deeply')
        text, deps = _msg_spec(type_name)
        parts = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                parts.append(f'\n{DELIMITER}MSG: {dep}\n')
                parts.append(append(dep, depth - 1))
        return ''.join(parts)

    return append(name, 50)


@lru_cache(maxsize=128)
def type_hash(name: str) -> str:
    """Return the ``RIHS01_...`` type description hash of ``name`` from its ``.json``.

    Returns ``''`` when the interface package ships no type description (pre-Iron ROS).
    """
    package, namespace, type_ = _split_type(name)
    full = f'{package}/{namespace}/{type_}'
    try:
        path = _interface_file(full, '.json')
    except DefinitionNotFoundError:
        return ''
    hashes = json.loads(path.read_text(encoding='utf-8')).get('type_hashes', [])
    for entry in hashes:
        if entry.get('type_name') == full:
            return str(entry.get('hash_string', ''))
    return ''


def ros_type_name(msg_type: Any) -> str:
    """Return ``pkg/msg/Type`` of a message class, an instance or a ``pkg/[msg/]Type`` name."""
    if isinstance(msg_type, str):
        return '/'.join(_split_type(msg_type))
    cls = msg_type if isinstance(msg_type, type) else type(msg_type)
    module = cls.__module__.split('.')
    if len(module) < 2:
        raise ValueError(f'{cls!r} is not a generated ROS 2 interface class')
    return f'{module[0]}/{module[1]}/{cls.__name__}'


def starts_with_header(definition: str) -> bool:
    """Whether the first field of a message definition is a ``std_msgs/Header``."""
    return bool(_HEADER_FIELD.match(_first_field(definition)))


def _first_field(definition: str) -> str:
    """Return the first line of a ``.msg`` text that is neither blank nor a comment."""
    for line in definition.splitlines():
        stripped = line.split('#', 1)[0].strip()
        if stripped:
            return stripped
    return ''


__all__ = ['DELIMITER', 'DefinitionNotFoundError', 'message_definition', 'ros_type_name',
           'starts_with_header', 'type_hash']
