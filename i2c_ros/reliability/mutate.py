"""Mutated and truncated copies of an MCAP file, for fuzzing ``analyze`` and ``replay``.

:func:`mutants` yields ``(kind, bytes)``: cut at a random offset, random bytes flipped,
a range zeroed or overwritten with garbage or with ``0xff`` (huge record lengths), a
range deleted or duplicated, the magic alone, an empty file, and garbage of the file's
length. Deterministic for a seed. No ROS here.
"""
from __future__ import annotations

import random
from collections.abc import Iterator

MAGIC = b'\x89MCAP0\r\n'
KINDS = ('truncate', 'flip', 'zero', 'garbage', 'ones', 'delete', 'duplicate', 'magic_only',
         'empty', 'all_garbage')
WEIGHTS = (4, 4, 1, 1, 1, 1, 1, 0, 0, 0.2)
"""How often each kind comes after the first of each (the last three are near-constant)."""


def _span(rng: random.Random, size: int) -> tuple[int, int]:
    start = rng.randrange(size)
    return start, min(size, start + rng.choice([1, 8, 64, 512, 4096, 65536]))


def mutate(data: bytes, kind: str, rng: random.Random) -> bytes:
    """One mutant of ``data`` of the given ``kind`` (one of :data:`KINDS`)."""
    size = len(data)
    if kind == 'truncate':
        return data[:rng.randrange(size)]
    if kind == 'flip':
        out = bytearray(data)
        for _ in range(rng.randint(1, 16)):
            out[rng.randrange(size)] ^= 1 << rng.randrange(8)
        return bytes(out)
    if kind in ('zero', 'garbage', 'ones'):
        start, end = _span(rng, size)
        fill = {'zero': bytes(end - start), 'ones': b'\xff' * (end - start),
                'garbage': rng.randbytes(end - start)}[kind]
        return data[:start] + fill + data[end:]
    if kind == 'delete':
        start, end = _span(rng, size)
        return data[:start] + data[end:]
    if kind == 'duplicate':
        start, end = _span(rng, size)
        return data[:end] + data[start:end] + data[end:]
    if kind == 'magic_only':
        return MAGIC
    if kind == 'empty':
        return b''
    return MAGIC + rng.randbytes(max(0, size - len(MAGIC)))


def mutants(data: bytes, count: int, seed: int = 0) -> Iterator[tuple[str, bytes]]:
    """``count`` mutants of ``data``: one of each kind, then kinds by :data:`WEIGHTS`."""
    rng = random.Random(seed)
    for i in range(count):
        kind = KINDS[i] if i < len(KINDS) else rng.choices(KINDS, WEIGHTS)[0]
        yield kind, mutate(data, kind, rng)


__all__ = ['KINDS', 'mutants', 'mutate']
