"""Work handed to another Python process, so that it runs beside this one on another core.

A job is a module-level function and its arguments, pickled to a file and run by a fresh
interpreter (``python -c``): unlike ``multiprocessing``'s fork it inherits no GL context, and
unlike its spawn it does not re-run the caller's main script. The job's environment is this
process's (``MUJOCO_GL`` included). :meth:`Job.wait` returns its result or raises
:class:`aros_sim.errors.ArosError` with the job's last error line.

A job started with ``inbox=True`` also gets messages while it runs: :meth:`Job.send` pickles
one to the worker's standard input, where a thread reads it at once into the ``inbox`` the
function iterates over (so a sender never waits on a busy worker); the inbox ends at
:meth:`Job.wait`.
"""

from __future__ import annotations

import importlib
import os
import pickle
import queue
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator
from typing import BinaryIO

from aros_sim.errors import ArosError


class Job:
    """A function running in a worker process (see :func:`start`)."""

    def __init__(self, fn: Callable, args: tuple, kwargs: dict, inbox: bool = False,
                 env: dict[str, str] | None = None) -> None:
        fd, self._path = tempfile.mkstemp(prefix="aros-job-", suffix=".pickle")
        with os.fdopen(fd, "wb") as f:
            pickle.dump((fn.__module__, fn.__qualname__, args, kwargs), f)
        code = "import sys; from aros_sim.jobs import _run; _run(sys.argv[1], sys.argv[2:])"
        # the worker's error output goes to a file: a pipe read only at the end could fill
        # and stop a long job
        self._log = tempfile.TemporaryFile(mode="w+")
        self._proc = subprocess.Popen(
            [sys.executable, "-c", code, self._path, *(["inbox"] if inbox else [])],
            stdin=subprocess.PIPE if inbox else subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=self._log,
            env=None if env is None else {**os.environ, **env})  # fmt: skip

    def send(self, message: object) -> None:
        """Pass ``message`` (picklable) to the job's inbox.

        Raises:
            ArosError: The worker has stopped; the message is its last error line.
        """
        try:
            pickle.dump(message, self._proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self._proc.stdin.flush()
        except (BrokenPipeError, OSError, ValueError):  # ValueError: the inbox was closed
            self._proc.wait()
            raise ArosError(self._last_error()) from None

    def wait(self):
        """The function's return value, once the worker has finished (its inbox, if any,
        ends first)."""
        try:
            if self._proc.stdin is not None and not self._proc.stdin.closed:
                try:
                    self._proc.stdin.close()
                except BrokenPipeError:
                    pass
            self._proc.wait()
            if self._proc.returncode != 0:
                raise ArosError(self._last_error())
            with open(self._path, "rb") as f:
                return pickle.load(f)
        finally:
            self._cleanup()

    def kill(self) -> None:
        """Stop the worker (if it still runs) and drop its result."""
        self._proc.kill()
        if self._proc.stdin is not None:
            try:
                self._proc.stdin.close()
            except OSError:
                pass
        self._proc.wait()
        self._cleanup()

    def _last_error(self) -> str:
        if self._log.closed:
            return "the worker was stopped"
        self._log.seek(0)
        lines = self._log.read().strip().splitlines()
        return lines[-1] if lines else f"exit code {self._proc.returncode}"

    def _cleanup(self) -> None:
        self._log.close()
        if os.path.exists(self._path):
            os.unlink(self._path)


def start(fn: Callable, *args, inbox: bool = False, env: dict[str, str] | None = None,
          **kwargs) -> Job:
    """Run ``fn(*args, **kwargs)`` (a module-level function, picklable arguments) in a
    worker process; :meth:`Job.wait` for its result.

    Args:
        inbox: Also pass ``fn`` the keyword argument ``inbox``: an iterator over the messages
            of :meth:`Job.send`, in order, that ends when :meth:`Job.wait` is called.
        env: Environment variables set for the worker, besides this process's.
    """
    return Job(fn, args, kwargs, inbox, env)


def _messages(stream: BinaryIO) -> Iterator[object]:
    """The messages on ``stream``, read by a thread as they come, until it closes."""
    box: queue.Queue = queue.Queue()
    end = object()

    def read() -> None:
        try:
            while True:
                box.put(pickle.load(stream))
        except EOFError:
            pass
        finally:
            box.put(end)

    threading.Thread(target=read, daemon=True).start()
    while (message := box.get()) is not end:
        yield message


def _run(path: str, options: list[str]) -> None:
    """The worker's side: load the job, run it, write its result over the job file."""
    with open(path, "rb") as f:
        module, name, args, kwargs = pickle.load(f)
    fn = importlib.import_module(module)
    for part in name.split("."):
        fn = getattr(fn, part)
    if "inbox" in options:
        kwargs["inbox"] = _messages(sys.stdin.buffer)
    result = fn(*args, **kwargs)
    with open(path, "wb") as f:
        pickle.dump(result, f)
