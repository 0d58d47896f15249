"""``mmp ARGS`` run by ``mmp_astar.cli.main.main(argv)`` in the test's own
process, as ``python -m mmp_astar.cli ARGS`` runs it, at a fraction of a
new interpreter's start-up (tests/support/run_helpers.py's ``mmp``).

What a process would give a test for free is done here by hand: stdout and
stderr captured (a warning logged reaching stderr, as in a new interpreter);
the exit status a process would have (SystemExit's code, main()'s return
value, 1 and the traceback on stderr for an exception that escapes); the
warnings filters an interpreter starts with, shown on stderr; sys.argv as
``-m`` sets it.

The interpreter state main() could change is compared before and after, put
back, and a difference fails the test: a second call in the same process
must start where the first did, and a thread left running that is not a
daemon (it would hold a process at exit) fails it too.
"""

from __future__ import annotations

import contextlib
import gc
import io
import logging
import os
import signal
import subprocess
import sys
import threading
import traceback
import warnings
from pathlib import Path

# What a Python started without -W or PYTHONWARNINGS filters (the warnings
# module's documented defaults), first match wins.
_DEFAULT_FILTERS = (
    ("default", DeprecationWarning, "__main__"),
    ("ignore", DeprecationWarning, ""),
    ("ignore", PendingDeprecationWarning, ""),
    ("ignore", ImportWarning, ""),
    ("ignore", ResourceWarning, ""),
)


# How long a thread the run started may take to end after main() returns.
THREAD_GRACE_S = 5.0


class _Timeout(BaseException):
    """Raised by SIGALRM when a call runs past its timeout; a BaseException
    so that main()'s ``except Exception`` cannot turn it into exit 1."""


def _on_alarm(signum, frame):
    raise _Timeout()


def _signals() -> dict:
    out = {}
    for sig in signal.valid_signals():
        try:
            out[sig] = signal.getsignal(sig)
        except (OSError, ValueError):
            pass
    return out


def _loggers() -> dict:
    """Each logger's (level, propagate, disabled), and its handlers where they
    are the interpreter's or this package's (the root and ``mmp_astar.*``): a
    library's own handlers come and go with its objects (a Dask cluster of an
    earlier test drops its DequeHandlers when it is collected)."""
    manager = logging.Logger.manager
    found = {"": logging.getLogger()}
    found.update((name, lg) for name, lg in manager.loggerDict.items() if isinstance(lg, logging.Logger))
    return {
        name: (lg.level, lg.propagate, lg.disabled, tuple(lg.handlers) if _own(name) else None)
        for name, lg in found.items()
    }


def _own(logger_name: str) -> bool:
    return logger_name in ("", "mmp_astar") or logger_name.startswith("mmp_astar.")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class _State:
    """The interpreter state a CLI run could leave changed behind it."""

    def __init__(self):
        self.signals = _signals()
        self.environ = dict(os.environ)
        self.cwd = os.getcwd()
        self.loggers = _loggers()
        self.path = list(sys.path)
        self.umask = _umask()
        self.threads = set(threading.enumerate())

    def changed_since(self, before: "_State", cwd: str) -> list:
        """What differs from ``before``, the working directory from ``cwd``. A
        logger made during the run is not compared: a library sets up its own
        on first import (requests adds a NullHandler), as it would in a process."""
        diffs = []
        for sig, handler in self.signals.items():
            if before.signals.get(sig) != handler and sig != signal.SIGALRM:
                diffs.append(f"handler of {signal.Signals(sig).name}")
        keys = set(self.environ) | set(before.environ)
        diffs += [f"os.environ[{k!r}]" for k in sorted(keys) if self.environ.get(k) != before.environ.get(k)]
        if self.cwd != cwd:
            diffs.append(f"working directory ({self.cwd})")
        for name, was in before.loggers.items():
            if self.loggers.get(name) != was:
                diffs.append(f"logger {name or 'root'!r}")
        if self.path != before.path:
            diffs.append("sys.path")
        if self.umask != before.umask:
            diffs.append("umask")
        # A thread the run started and left running that is not a daemon
        # would hold a real process at exit (after a grace period to end).
        for t in self.threads - before.threads:
            if not t.daemon:
                t.join(THREAD_GRACE_S)
                if t.is_alive():
                    diffs.append(f"thread {t.name!r} still running")
        return diffs

    def restore(self) -> None:
        for sig, handler in self.signals.items():
            if handler is not None and signal.getsignal(sig) != handler:
                signal.signal(sig, handler)
        os.environ.clear()
        os.environ.update(self.environ)
        os.chdir(self.cwd)
        for name, (level, propagate, disabled, handlers) in self.loggers.items():
            lg = logging.getLogger(name) if name else logging.getLogger()
            lg.setLevel(level)
            lg.propagate, lg.disabled = propagate, disabled
            if handlers is not None:
                lg.handlers[:] = list(handlers)
        sys.path[:] = self.path
        os.umask(self.umask)


def _show_warning(message, category, filename, lineno, file=None, line=None):
    # The interpreter's own rendering, on the stderr of the run (the one captured).
    (file or sys.stderr).write(warnings.formatwarning(message, category, filename, lineno, line))


@contextlib.contextmanager
def _fresh_root_logger(problems: list):
    """The root logger as a new interpreter has it (no handlers, WARNING):
    a warning logged by the run then reaches logging's last-resort handler,
    which writes it to the run's stderr, as in a process (pytest's handlers
    would otherwise take it). What the run leaves on it is a problem."""
    root = logging.getLogger()
    level, handlers = root.level, root.handlers[:]
    root.handlers[:] = []
    root.setLevel(logging.WARNING)
    try:
        yield
    finally:
        if root.handlers or root.level != logging.WARNING:
            problems.append("logger 'root'")
        root.handlers[:] = handlers
        root.setLevel(level)


def exit_status(code) -> tuple:
    """(status, text for stderr) of ``sys.exit(code)`` as the interpreter ends on it."""
    if code is None:
        return 0, ""
    if isinstance(code, int):
        return code % 256, ""
    return 1, f"{code}\n"


def run_main(argv: list, *, timeout=None, cwd=None, environ=None) -> subprocess.CompletedProcess:
    """``environ``: the environment during the run (as a process's ``env=``), put back after."""
    import mmp_astar.cli
    from mmp_astar.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    before = _State()
    argv_then = [str(Path(mmp_astar.cli.__file__).with_name("__main__.py")), *argv]
    saved_argv = sys.argv
    previous_alarm = signal.signal(signal.SIGALRM, _on_alarm)
    timed_out = False
    during = dict(os.environ)
    leftover: list = []
    try:
        with (
            contextlib.redirect_stdout(out),
            contextlib.redirect_stderr(err),
            warnings.catch_warnings(),
            _fresh_root_logger(leftover),
        ):
            warnings.resetwarnings()
            for action, category, module in reversed(_DEFAULT_FILTERS):
                warnings.filterwarnings(action, category=category, module=module)
            warnings.showwarning = _show_warning
            sys.argv = list(argv_then)
            if cwd is not None:
                os.chdir(cwd)
            if environ is not None:
                os.environ.clear()
                os.environ.update(environ)
            during = dict(os.environ)
            if timeout is not None:
                signal.setitimer(signal.ITIMER_REAL, float(timeout))
            try:
                status, text = exit_status(main(list(argv)))
            except SystemExit as exc:
                status, text = exit_status(exc.code)
            except _Timeout:
                timed_out = True
                status, text = -signal.SIGKILL, ""
            except KeyboardInterrupt:
                raise  # the person running pytest pressed Ctrl-C
            except BaseException:  # noqa: BLE001 - what the interpreter would print and exit 1 on
                status, text = 1, traceback.format_exc()
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            # What the run no longer holds is finalized, as at a process's exit
            # (an sqlite connection closes and removes its -wal and -shm files).
            gc.collect()
            err.write(text)
    finally:
        leftover += ["sys.argv"] if sys.argv != argv_then else []
        signal.signal(signal.SIGALRM, previous_alarm)
        sys.argv = saved_argv
        now = _State()
        leftover += [
            f"os.environ[{k!r}]" for k in sorted(set(now.environ) | set(during)) if now.environ.get(k) != during.get(k)
        ]
        now.environ = before.environ  # compared above with the run's own
        leftover += now.changed_since(before, cwd=os.path.realpath(cwd) if cwd is not None else before.cwd)
        before.restore()
    args = [sys.executable, "-m", "mmp_astar.cli", *argv]
    if timed_out:
        raise subprocess.TimeoutExpired(args, timeout, output=out.getvalue(), stderr=err.getvalue())
    assert not leftover, f"main({argv}) left changed behind it: {', '.join(leftover)}"
    return subprocess.CompletedProcess(args, status, out.getvalue(), err.getvalue())
