"""What a measured figure needs beside it: the machine, its load, the date and the code.

One place for the CPU model, the load average and the code's version, so that the bench,
Table 1 and the reliability reports describe a run the same way (method section 9).
"""
from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path


def version() -> str:
    """The installed i2c_ros distribution's version (``unknown`` when run from a bare tree)."""
    try:
        return metadata.version('i2c_ros')
    except metadata.PackageNotFoundError:
        return 'unknown'


def cpu_model() -> str:
    """The CPU model from ``/proc/cpuinfo`` (else :func:`platform.processor`)."""
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as f:
            for line in f:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def load_average() -> list[float]:
    """1, 5 and 15 minute load averages (empty where the OS has none)."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):
        return []


def load_text() -> str:
    """The load averages as ``uptime`` prints them (``unknown`` where the OS has none)."""
    load = load_average()
    return ', '.join(f'{v:.2f}' for v in load) if load else 'unknown'


def commit() -> str | None:
    """The git commit of the source tree this module runs from.

    ``None`` unless the package sits at the top of a git work tree, as in a clone: an
    installed copy (a venv's or colcon's site-packages) inside some other repository
    must not report that repository's commit.
    """
    package = Path(__file__).resolve().parents[1]
    try:
        out = subprocess.run(['git', 'rev-parse', '--show-toplevel', 'HEAD'], cwd=package,
                             capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    lines = out.stdout.split()
    if out.returncode != 0 or len(lines) != 2 or Path(lines[0]).resolve() != package.parent:
        return None
    return lines[1] if len(lines[1]) == 40 else None


def describe() -> dict[str, object]:
    """CPU, cores, platform, versions, load, UTC date and commit of the running code."""
    import numpy as np

    return {'cpu': cpu_model(), 'cores': os.cpu_count(), 'platform': platform.platform(),
            'python': sys.version.split()[0], 'numpy': np.__version__,
            'load_average': load_average(),
            'date_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
            'i2c_ros': version(), 'commit': commit()}
