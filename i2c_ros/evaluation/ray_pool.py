"""Sweeps on a Ray cluster (optional extra ``ray``: ``pip install i2c_ros[ray]``).

:func:`run_on_ray` runs ``fn(*args)`` for every ``(key, args)`` as one Ray task on the
cluster at ``address`` (``'local'`` starts a local Ray instance) and yields
``(key, result)`` as tasks finish. The local process pool stays the default of every sweep.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any


def run_on_ray(address: str, fn: Callable[..., Any], items: Sequence[tuple[Any, tuple]]
               ) -> Iterator[tuple[Any, Any]]:
    """Run ``fn(*args)`` for each ``(key, args)`` on Ray; yield ``(key, result)`` as done."""
    try:
        import ray
    except ImportError:
        raise RuntimeError('--address needs Ray: pip install "i2c_ros[ray]"') from None
    started = not ray.is_initialized()
    if started:
        ray.init(address=None if address == 'local' else address,
                 include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(fn)
        refs = {remote.remote(*args): key for key, args in items}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                yield refs.pop(ref), ray.get(ref)
    finally:
        if started:
            ray.shutdown()
