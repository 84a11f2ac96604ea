"""The ``i2c-ros`` console script (:mod:`i2c_ros.commands.dispatch` holds the commands)."""
from __future__ import annotations

import sys

from i2c_ros.commands import dispatch
from i2c_ros.numerics import jit


def main(argv: list[str] | None = None) -> int:
    """Set numba up (:func:`i2c_ros.numerics.jit.setup`), then run the command of ``argv``.

    The set-up comes first because building the parser imports every command module, and
    with them the compiled kernels.
    """
    jit.setup()
    return dispatch.main(argv)


__all__ = ['main']

if __name__ == '__main__':
    sys.exit(main())
