"""Print pip's package sources as uv options (``--index-url``, ``--extra-index-url``, ...).

pip reads them from its configuration files and ``PIP_*`` variables; uv reads neither, so
scripts/setup-venv.sh hands them over, and both install from the same places.
"""
from __future__ import annotations

import os
import subprocess
import sys

OPTIONS = ('index-url', 'extra-index-url', 'find-links')


def configured(option: str) -> list[str]:
    """The values pip uses for ``option``: its ``PIP_`` variable, else its configuration."""
    value = os.environ.get('PIP_' + option.upper().replace('-', '_'))
    if value is None:
        out = subprocess.run([sys.executable, '-m', 'pip', 'config', 'get', f'global.{option}'],
                             capture_output=True, text=True)
        value = out.stdout if out.returncode == 0 else ''
    return value.split()


def main() -> None:
    """Print the options on one line."""
    print(' '.join(f'--{option} {value}' for option in OPTIONS
                   for value in configured(option)))


if __name__ == '__main__':
    main()
