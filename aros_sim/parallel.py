"""Independent planning work on more than one core: a map over forked copies of this process.

A grasp choice scores each candidate grasp by NLPs that do not depend on each other (its
grasp posture; its placement's postures). :func:`fork_map` evaluates such calls in
``workers`` processes: ``workers - 1`` forked children and this process, each taking the next
item not yet taken. A child is a copy of this process at the fork (the planner's built
problems included, nothing to rebuild or send) and sends back only the results, pickled;
whatever else it changes (the caches of the problems it built) is lost with it. So ``fn``
must be a function of its item and of the state at the fork: then the results are those of
``[fn(x) for x in items]``, whichever process computed them.

Forks are made only from the main thread (a fork keeps only the thread that makes it) and
only where the platform has ``os.fork``; otherwise, with one worker or one item, the map runs
here. A child that fails (an exception, a crash) leaves its items to this process, which
computes them again, and raises if they raise here too. A child ignores Ctrl-C; an
interrupted map kills its children.
"""

from __future__ import annotations

import os
import pickle
import signal
import struct
import tempfile
import threading
from collections.abc import Callable, Sequence
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")

_INDEX = struct.Struct("<i")  # an item's index, as written to the claims pipe
#: How much a child yields to other processes (os.nice): a run's video, rendered alongside
#: by its own worker, keeps up with the run, and what is left of it at the end is less.
CHILD_NICE = 10
#: Items one map may have: their indices are written to the claims pipe at once, and
#: must fit its buffer (64 KiB on Linux).
MAX_ITEMS = 16384


def default_workers(limit: int = 4) -> int:
    """Processes a grasp choice may use: the cores this process may run on, at most
    ``limit`` (a choice rarely has more than a dozen candidates)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(limit, cores))


def can_fork() -> bool:
    """Whether :func:`fork_map` forks here (see the module docstring)."""
    return hasattr(os, "fork") and threading.current_thread() is threading.main_thread()


def fork_map(fn: Callable[[T], R], items: Sequence[T], workers: int) -> list[R]:
    """``[fn(x) for x in items]``, computed by up to ``workers`` processes (see the module
    docstring). ``workers`` below 1 counts as 1; at most ``MAX_ITEMS`` items."""
    n = len(items)
    if n > MAX_ITEMS:
        raise ValueError(f"fork_map takes at most {MAX_ITEMS} items, got {n}")
    workers = min(max(int(workers), 1), n)
    if workers <= 1 or not can_fork():
        return [fn(x) for x in items]
    read_end, write_end = os.pipe()  # the items' indices: each process reads the next one
    try:
        os.write(write_end, b"".join(_INDEX.pack(i) for i in range(n)))
    finally:
        os.close(write_end)
    children: dict[int, object] = {}  # pid: the file its results come back in
    results: dict[int, R] = {}
    try:
        for _ in range(workers - 1):
            out = tempfile.TemporaryFile()
            pid = os.fork()
            if pid == 0:  # the child: never returns
                _child(fn, items, read_end, out)
            children[pid] = out
        for i in _claims(read_end):
            results[i] = fn(items[i])
        for pid in list(children):
            _, status = os.waitpid(pid, 0)
            out = children.pop(pid)
            with out:
                if os.waitstatus_to_exitcode(status) == 0:
                    out.seek(0)
                    results.update(pickle.load(out))
    finally:
        os.close(read_end)
        for pid, out in children.items():  # an exception or Ctrl-C here: stop the children
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
            out.close()
    for i in range(n):  # a failed child's items
        if i not in results:
            results[i] = fn(items[i])
    return [results[i] for i in range(n)]


def _claims(read_end: int):  # noqa: ANN202
    """The indices this process takes, one at a time, until none is left."""
    while True:
        raw = os.read(read_end, _INDEX.size)
        if len(raw) < _INDEX.size:
            return
        yield _INDEX.unpack(raw)[0]


def _child(fn: Callable, items: Sequence, read_end: int, out) -> None:  # noqa: ANN001
    """A forked child's work: its items' results into ``out``; exits without returning
    (exit status 1 where ``fn`` raised: the parent computes that child's items again)."""
    code = 1
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        os.nice(CHILD_NICE)
        done = {i: fn(items[i]) for i in _claims(read_end)}
        pickle.dump(done, out, protocol=pickle.HIGHEST_PROTOCOL)
        out.flush()
        code = 0
    except BaseException:  # noqa: BLE001 - reported by the exit status; the parent redoes it
        pass
    finally:
        os._exit(code)
