"""Run many ``i2c-ros`` command lines in one process and report each outcome as JSON.

``python -m i2c_ros.reliability.cli_worker JOBS.json``: ``JOBS.json`` is a list of
``{"argv": [...], "timeout": s}``. Each job runs :func:`~i2c_ros.commands.dispatch.main`
as the console script would (its stdout and stderr captured) and prints one line:
``index``, the exit code, ``traceback`` (an exception escaped: the real command would have
printed a traceback), ``hang`` (still running after its timeout, stopped by SIGALRM),
``non_finite`` (``NaN`` or ``Infinity`` in the output), the first error line and the
seconds taken. A job that kills the process (a crash in C code) leaves no line; the
harness notices. No ROS imports here (``replay`` imports rclpy itself).
"""
from __future__ import annotations

import contextlib
import io
import json
import re
import signal
import sys
import time
from types import FrameType
from typing import Any

from i2c_ros.commands import dispatch
from i2c_ros.numerics import jit

NON_FINITE = re.compile(r'\b(NaN|-?Infinity)\b')


class JobTimeoutError(BaseException):
    """Raised by SIGALRM when a job runs past its timeout."""


def _alarm(signum: int, frame: FrameType | None) -> None:
    raise JobTimeoutError


def run_job(index: int, argv: list[str], timeout: float) -> dict[str, Any]:
    """Run one command line (module docstring); return its outcome."""
    out, err = io.StringIO(), io.StringIO()
    outcome: dict[str, Any] = {'index': index, 'code': None, 'traceback': False,
                               'hang': False, 'exception': ''}
    start = time.monotonic()
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            outcome['code'] = dispatch.main(argv)
    except JobTimeoutError:
        outcome['hang'] = True
    except SystemExit as done:
        outcome['code'] = done.code if isinstance(done.code, int) else 1
    except BaseException as error:  # noqa: BLE001 - an escaped exception is what we count
        outcome['traceback'] = True
        outcome['exception'] = f'{type(error).__name__}: {error}'[:300]
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    text = out.getvalue() + err.getvalue()
    outcome['non_finite'] = bool(NON_FINITE.search(out.getvalue()))
    outcome['traceback'] = outcome['traceback'] or 'Traceback (most recent' in text
    outcome['error'] = next((ln for ln in err.getvalue().splitlines() if 'error' in ln), '')[:300]
    outcome['seconds'] = time.monotonic() - start
    return outcome


def main(argv: list[str] | None = None) -> int:
    """Run the jobs of the file named in ``argv`` (module docstring).

    Numba is set up first (:func:`i2c_ros.numerics.jit.setup`), as by the console script.
    """
    jit.setup()
    args = sys.argv[1:] if argv is None else argv
    with open(args[0]) as f:
        jobs = json.load(f)
    first = int(args[1]) if len(args) > 1 else 0
    signal.signal(signal.SIGALRM, _alarm)
    for index in range(first, len(jobs)):
        job = jobs[index]
        print(json.dumps(run_job(index, job['argv'], float(job['timeout']))), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
