"""Sub-commands of ``i2c-ros`` (see :mod:`i2c_ros.cli`)."""


class CommandError(Exception):
    """A user-facing error: printed as one line, exit code 2."""
