"""Serialise ROS 2 messages to exact CDR bytes for the bag writer (rclpy's serialiser).

:func:`serialize` is ``rclpy.serialization.serialize_message`` with the result cut to the
message's exact XCDR1 length (:func:`cdr_length`), which readers that check the length
(``rosbags``) need. The bag writer (:mod:`i2c_ros.bag.writer`) takes these bytes.
"""
from __future__ import annotations

from typing import Any

from rclpy.serialization import serialize_message

_BASIC_SIZES = {'boolean': 1, 'octet': 1, 'char': 1, 'int8': 1, 'uint8': 1, 'wchar': 2,
                'int16': 2, 'uint16': 2, 'int32': 4, 'uint32': 4, 'float': 4, 'int64': 8,
                'uint64': 8, 'double': 8}


class _UnsupportedFieldError(TypeError):
    """A field type whose CDR size :func:`cdr_length` does not compute."""


def _align(pos: int, size: int) -> int:
    size = min(size, 8)
    return (pos + size - 1) // size * size


def _items_end(value_type: Any, values: Any, pos: int) -> int:
    count = len(values)
    if count == 0:
        return pos
    if type(value_type).__name__ == 'BasicType':
        size = _BASIC_SIZES.get(value_type.typename)
        if size is None:
            raise _UnsupportedFieldError(value_type.typename)
        return _align(pos, size) + count * size
    for item in values:
        pos = _field_end(value_type, item, pos)
    return pos


def _field_end(slot: Any, value: Any, pos: int) -> int:
    kind = type(slot).__name__
    if kind == 'BasicType':
        size = _BASIC_SIZES.get(slot.typename)
        if size is None:
            raise _UnsupportedFieldError(slot.typename)
        return _align(pos, size) + size
    if kind in ('UnboundedString', 'BoundedString'):
        return _align(pos, 4) + 4 + len(value.encode('utf-8')) + 1
    if kind == 'NamespacedType':
        return _struct_end(value, pos)
    if kind == 'Array':
        return _items_end(slot.value_type, value, pos)
    if kind in ('UnboundedSequence', 'BoundedSequence'):
        return _items_end(slot.value_type, value, _align(pos, 4) + 4)
    raise _UnsupportedFieldError(kind)


def _struct_end(msg: Any, pos: int) -> int:
    for name, slot in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True):
        pos = _field_end(slot, getattr(msg, name), pos)
    return pos


def cdr_length(msg: Any) -> int | None:
    """Return the exact XCDR1 length (with the 4-byte encapsulation) of a message.

    Walks the generated class's ``SLOT_TYPES`` with plain CDR alignment (each primitive
    aligned to its size, at most 8, from the start of the payload). Returns ``None`` for
    field types it does not handle (wide strings, ``long double``).
    """
    try:
        return 4 + _struct_end(msg, 0)
    except _UnsupportedFieldError:
        return None


def serialize(msg: Any) -> bytes:
    """Serialise a message with ``rclpy.serialization.serialize_message`` (real CDR).

    ``rmw_serialize`` of Fast DDS sizes the buffer by its estimate, which can leave a few
    undefined bytes after the message (4 for a ``JointState``); readers that check the
    length (``rosbags``) reject those, so the result is cut to :func:`cdr_length`.
    """
    data = serialize_message(msg)
    length = cdr_length(msg)
    return data[:length] if length is not None and length <= len(data) else data


__all__ = ['cdr_length', 'serialize']
