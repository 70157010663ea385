"""Work handed to another Python process, so that it runs beside this one on another core.

A job is a module-level function and its arguments, pickled to a file and run by a fresh
interpreter (``python -c``): unlike ``multiprocessing``'s fork it inherits no GL context, and
unlike its spawn it does not re-run the caller's main script. The job's environment is this
process's (``MUJOCO_GL`` included). :meth:`Job.wait` returns its result or raises
:class:`aros_sim.errors.ArosError` with the job's last error line.
"""

from __future__ import annotations

import importlib
import os
import pickle
import subprocess
import sys
import tempfile
from collections.abc import Callable

from aros_sim.errors import ArosError


class Job:
    """A function running in a worker process (see :func:`start`)."""

    def __init__(self, fn: Callable, args: tuple, kwargs: dict) -> None:
        fd, self._path = tempfile.mkstemp(prefix="aros-job-", suffix=".pickle")
        with os.fdopen(fd, "wb") as f:
            pickle.dump((fn.__module__, fn.__qualname__, args, kwargs), f)
        code = "import sys; from aros_sim.jobs import _run; _run(sys.argv[1])"
        self._proc = subprocess.Popen([sys.executable, "-c", code, self._path],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                      text=True)

    def wait(self):
        """The function's return value, once the worker has finished."""
        try:
            _, err = self._proc.communicate()
            if self._proc.returncode != 0:
                lines = err.strip().splitlines()
                raise ArosError(lines[-1] if lines else f"exit code {self._proc.returncode}")
            with open(self._path, "rb") as f:
                return pickle.load(f)
        finally:
            os.unlink(self._path)


def start(fn: Callable, *args, **kwargs) -> Job:
    """Run ``fn(*args, **kwargs)`` (a module-level function, picklable arguments) in a
    worker process; :meth:`Job.wait` for its result."""
    return Job(fn, args, kwargs)


def _run(path: str) -> None:
    """The worker's side: load the job, run it, write its result over the job file."""
    with open(path, "rb") as f:
        module, name, args, kwargs = pickle.load(f)
    fn = importlib.import_module(module)
    for part in name.split("."):
        fn = getattr(fn, part)
    result = fn(*args, **kwargs)
    with open(path, "wb") as f:
        pickle.dump(result, f)
