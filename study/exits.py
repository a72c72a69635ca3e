"""Exit status of every command, the errors that map onto it, and Ctrl-C / SIGTERM handling.

Exit codes of ``python -m study ...`` (and of every make target, which passes them through):

====  ==========================================================================================
0     the job completed; its outputs are in place
1     the job ran but failed: a diverged or failed simulation (its time and cause on one line),
      or outputs that could not be written; earlier outputs are untouched
2     bad input (parameter table, scenario file, override or command-line argument): the message
      names the file and row, the TOML key path or the argument, and what was expected; nothing
      was simulated
130   interrupted by Ctrl-C (SIGINT) or terminated by SIGTERM (``kill``, a batch scheduler's
      time limit): stopped within a second, earlier outputs untouched, the part that was complete
      kept in a folder marked incomplete; the message names the signal
====  ==========================================================================================

SIGTERM is treated exactly like SIGINT and ends with the same 130: what a stopped job leaves behind
is the same whichever signal stopped it, and ``sweep`` (whose driver handled SIGTERM first) already
exits 130 for both, so one code means "stopped from outside, outputs settled".

Ctrl-C inside Exudyn: a pre-step function that raises stops ``SolveDynamic``, but the solver hands
the exception back wrapped (a ``SystemError``/``ModelError``), so a ``KeyboardInterrupt`` raised in
the hook would look like a solver failure. :func:`sigint_guard` therefore installs a handler of
SIGINT and SIGTERM that records the request (:func:`interrupt_requested`) before raising :class:`Interrupted`; code that
catches a solver exception asks :func:`interrupt_requested` (or :func:`caused_by_interrupt`) and
re-raises :class:`Interrupted`. Inside :func:`critical` (renaming result folders into place) the
interrupt is deferred to the end of the block, so a folder swap is never cut in half.
"""
from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
#: 128 + SIGPIPE: the reader of the standard output went away (``| head``), as a shell tool reports it
EXIT_BROKEN_PIPE = 141

#: One paragraph for ``--help`` epilogs and the README.
EXIT_CODES_HELP = (
    "exit status: 0 completed; 1 run diverged or failed (time and cause on one line), or outputs "
    "could not be written; 2 bad input (file and row, TOML key or argument named); 130 interrupted "
    "by Ctrl-C or terminated by SIGTERM (earlier outputs untouched, the complete part kept in a folder "
    "marked incomplete); 141 the reader of the standard output closed it early (e.g. piped to head)")


class InputError(ValueError):
    """Bad input (exit 2): the message names the file and row, the key path or the argument."""


class RunFailed(RuntimeError):
    """A job ran and failed (exit 1); ``failure`` is the one-line cause, ``folder`` the partial results."""

    def __init__(self, failure: str, folder=None):
        super().__init__(failure)
        self.failure = failure
        self.folder = folder


class Interrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM (exit 130). ``folder`` is where the complete part of the job was kept, if anywhere.

    The default message names the signal that arrived (:func:`interrupt_reason`)."""

    def __init__(self, message: str | None = None, folder=None, result=None):
        message = interrupt_reason() if message is None else message
        super().__init__(message)
        self.message = message
        self.folder = folder
        self.result = result


#: Seconds the watchdog waits for the Python-level handler before it stops the process itself.
HARD_STOP_GRACE_S = 0.5


#: The signals that stop a job cleanly, and how a message names each.
STOP_SIGNALS = {signal.SIGINT: "interrupted by Ctrl-C", signal.SIGTERM: "terminated by SIGTERM"}


class _State:
    requested = False
    signum = signal.SIGINT      # the last stop signal that arrived
    critical_depth = 0
    deferred = False
    installed = False
    handled = 0                 # stop signals seen by the Python-level handler
    hard_stop = []              # callables run by the watchdog before it ends the process


def on_hard_stop(callback):
    """Register ``callback()`` to run if the watchdog has to end the process (returns an unregister function)."""
    _state.hard_stop.append(callback)

    def remove():
        if callback in _state.hard_stop:
            _state.hard_stop.remove(callback)
    return remove


_state = _State()


def interrupt_requested() -> bool:
    """Whether SIGINT or SIGTERM arrived since :func:`sigint_guard` was entered (or :func:`reset_interrupt`)."""
    return _state.requested


def interrupt_reason() -> str:
    """'interrupted by Ctrl-C' or 'terminated by SIGTERM': the last stop signal, for messages."""
    return STOP_SIGNALS.get(_state.signum, STOP_SIGNALS[signal.SIGINT])


def reset_interrupt() -> None:
    _state.requested = False
    _state.deferred = False
    _state.signum = signal.SIGINT


def caused_by_interrupt(exc: BaseException) -> bool:
    """True if ``exc`` is, wraps or was caused by a KeyboardInterrupt, or SIGINT was requested."""
    if _state.requested:
        return True
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _handler(signum, frame):
    _state.signum = signum
    _state.requested = True
    _state.handled += 1
    if _state.critical_depth > 0:
        _state.deferred = True
        return
    raise Interrupted()


@contextlib.contextmanager
def sigint_guard():
    """Install this module's handler of SIGINT and SIGTERM for the duration of the block (main thread
    only); both stop the job the same way."""
    if threading.current_thread() is not threading.main_thread() or _state.installed:
        yield
        return
    previous = {sig: signal.signal(sig, _handler) for sig in STOP_SIGNALS}
    _state.installed = True
    reset_interrupt()
    rfd, wfd = os.pipe()
    os.set_blocking(wfd, False)
    old_fd = signal.set_wakeup_fd(wfd, warn_on_full_buffer=False)
    watchdog = threading.Thread(target=_watch, args=(rfd,), name="sigint-watchdog", daemon=True)
    watchdog.start()
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        signal.set_wakeup_fd(old_fd)
        os.close(wfd)                      # the watchdog reads end-of-file and returns
        _state.installed = False


def _watch(rfd: int) -> None:
    """Stop the process if Ctrl-C or SIGTERM is not handled in Python within HARD_STOP_GRACE_S.

    Python runs its signal handlers only between bytecodes of the main thread; during a long call
    into C++ that never calls back (e.g. a solve without a pre-step hook) the handler would wait for
    the call to return. The wake-up file descriptor is written at once by the C-level handler, so
    this thread notices the signal and, if the main thread has not handled it in time, runs the
    registered clean-ups (partial folders) and exits with 130. A signal whose handler is not this
    module's at that moment (a sweep's driver has its own SIGTERM handler) is left to that handler.
    """
    received = 0
    try:
        while True:
            data = os.read(rfd, 64)
            if not data:
                return
            received += data.count(signal.SIGINT) + (data.count(signal.SIGTERM) if _ours(signal.SIGTERM) else 0)
            if received == 0:
                continue
            deadline = time.monotonic() + HARD_STOP_GRACE_S
            while time.monotonic() < deadline and _state.handled < received:
                time.sleep(0.02)
            if _state.handled < received and _state.installed:
                for callback in list(_state.hard_stop):
                    try:
                        callback()
                    except Exception:
                        pass
                sys.stderr.write(f"\n{interrupt_reason()} inside a solver call: stopped; earlier outputs "
                                 "untouched, nothing of this job was completed\n")
                sys.stderr.flush()
                os._exit(EXIT_INTERRUPTED)
    finally:
        os.close(rfd)


def _ours(sig) -> bool:
    try:
        return signal.getsignal(sig) is _handler
    except (ValueError, OSError):
        return False


@contextlib.contextmanager
def critical():
    """Defer Ctrl-C and SIGTERM to the end of the block (used around renames that must not be cut in half)."""
    _state.critical_depth += 1
    try:
        yield
    finally:
        _state.critical_depth -= 1
        if _state.critical_depth == 0 and _state.deferred:
            _state.deferred = False
            raise Interrupted()
