"""Ctrl-C that is not lost inside an IPOPT solve.

CasADi's IPOPT interface checks for Ctrl-C during a solve, but it catches the
``KeyboardInterrupt`` that Python's handler raises: the solve ends with the status
``NonIpopt_Exception_Thrown``, CasADi prints a warning, and the program carries on as if
nothing had happened. Under :func:`sticky_interrupts`, SIGINT raises ``KeyboardInterrupt`` as
usual, and a trace function follows it up through the frames that were running; a frame that
goes on as if nothing had happened raises it again (the trace is active only from the signal
to the end of the block). Output to ``sys.stderr`` is dropped from the signal on, so CasADi's
warning does not land beside the command's one-line "interrupted".
"""

from __future__ import annotations

import io
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from types import FrameType


class _Pending:
    """A Ctrl-C on its way: the frames that were running when it came, and what it changed
    (the trace function and ``sys.stderr``) until it is settled."""

    def __init__(self, frame: FrameType | None) -> None:
        self.previous_trace = sys.gettrace()
        self.stderr = sys.stderr
        self.frames: dict[int, FrameType] = {}
        self.unwinding: set[int] = set()  # frames the KeyboardInterrupt has passed through
        while frame is not None:
            frame.f_trace = _trace
            self.frames[id(frame)] = frame
            frame = frame.f_back
        sys.stderr = io.StringIO()
        sys.settrace(_trace)

    def undo(self) -> None:
        sys.settrace(self.previous_trace)
        for frame in self.frames.values():
            if frame.f_trace is _trace:
                frame.f_trace = None
        self.frames.clear()
        sys.stderr = self.stderr


_pending: _Pending | None = None


def _settle() -> None:
    global _pending
    if _pending is not None:
        _pending.undo()
        _pending = None


def _trace(frame: FrameType, event: str, arg):
    """Watches the frames that were running: the KeyboardInterrupt must pass through each one
    on its way up. One that goes on instead (a line, a return, another error) without it
    having passed means that C code below caught it (CasADi calls Python callbacks, and an
    exception raised in one may be caught on the C side): raise it again, there."""
    pending = _pending
    if pending is None or event == "call" or id(frame) not in pending.frames:
        return None
    if id(frame) in pending.unwinding:
        return _trace  # except/finally blocks of a frame it is passing through: let them run
    if event == "exception" and issubclass(arg[0], KeyboardInterrupt):
        pending.unwinding.add(id(frame))
        return _trace
    _settle()
    raise KeyboardInterrupt


@dataclass
class Interrupts:
    """What :func:`sticky_interrupts` saw: ``received`` turns true with the first Ctrl-C."""

    received: bool = False


_seen: Interrupts | None = None


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    global _pending
    if _seen is not None:
        _seen.received = True
    if _pending is None:
        _pending = _Pending(frame)
    raise KeyboardInterrupt


@contextmanager
def sticky_interrupts() -> Iterator[Interrupts]:
    """Within the block, Ctrl-C raises ``KeyboardInterrupt`` even across a CasADi solve.

    Yields an :class:`Interrupts` whose ``received`` tells, also after the block, whether
    Ctrl-C came: some extensions turn the KeyboardInterrupt raised inside them into an error
    of their own (ctypes an ``ArgumentError``, pybind11 modules an ``ImportError``).
    A no-op outside the main thread (only it receives signals) and where SIGINT is ignored.
    """
    global _seen
    seen = Interrupts()
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is signal.SIG_IGN):
        yield seen
        return
    outer, _seen = _seen, seen
    previous = signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield seen
    finally:
        signal.signal(signal.SIGINT, previous)
        _settle()
        _seen = outer
