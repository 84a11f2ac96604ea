"""The ``i2c-ros`` console script (:mod:`i2c_ros.commands.dispatch` holds the commands)."""
from __future__ import annotations

import sys

from i2c_ros.commands.dispatch import main

__all__ = ['main']

if __name__ == '__main__':
    sys.exit(main())
