"""The signals that stop a run -- SIGINT (Ctrl-C), SIGTERM, SIGHUP -- and how ftmanip takes them.

Outside a co-simulation a signal raises (:class:`Interrupted`, or KeyboardInterrupt for SIGINT),
so ``finally`` blocks remove temporary folders and files.  While FMUs run, a signal only sets a
flag (:class:`Deferred`) checked at every communication step, by the C loop too: raised inside an
FMU's Python code it would become fmi2Fatal and free the instance under the importer's feet.  The exit code is the
shell's, 128 + the signal number (130, 143, 129).
"""

from __future__ import annotations

import ctypes
import signal
import threading

SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


def exit_code(signum: int) -> int:
    return 128 + int(signum)


def name(signum: int) -> str:
    return signal.Signals(signum).name


class Interrupted(BaseException):
    """A stopping signal (not an Exception: ``except Exception`` does not swallow it)."""

    def __init__(self, signum: int):
        super().__init__(f"interrupted by {name(signum)}")
        self.signum = signum
        self.exit_code = exit_code(signum)


def _raise(signum, frame):
    raise Interrupted(signum)


class _Handlers:
    """Install ``handler`` for SIGNALS (main thread only) and restore the previous ones on exit."""

    handler = None
    signals = SIGNALS

    def __enter__(self):
        self._old = {}
        if threading.current_thread() is threading.main_thread():
            for s in self.signals:
                self._old[s] = signal.signal(s, self.handler)
        return self

    def __exit__(self, *exc):
        for s, old in self._old.items():
            signal.signal(s, old)
        return False


class Raising(_Handlers):
    """SIGTERM and SIGHUP raise :class:`Interrupted` (SIGINT keeps raising KeyboardInterrupt)."""

    signals = tuple(s for s in SIGNALS if s != signal.SIGINT)

    @staticmethod
    def handler(signum, frame):
        _raise(signum, frame)


class Deferred(_Handlers):
    """Every stopping signal sets :attr:`signum` (the first one is kept) instead of raising;
    :attr:`flag` holds it too, as a C int the master's C loop polls."""

    def __enter__(self):
        self.signum = None
        self.flag = ctypes.c_int(0)
        self.handler = self._flag
        return super().__enter__()

    def _flag(self, signum, frame):
        if self.signum is None:
            self.signum = signum
            self.flag.value = signum

    def raise_pending(self):
        """Raise the signal that arrived (KeyboardInterrupt for SIGINT, else Interrupted), if any."""
        if self.signum is not None:
            if self.signum == signal.SIGINT:
                raise KeyboardInterrupt
            raise Interrupted(self.signum)
