"""How a command ends: the exit codes' causes and their one-line messages.

The signal that stopped the command (Ctrl-C, or SIGTERM as batch schedulers send it, handled
alike with its own exit code), :class:`RunFailed` (exit code 3), the errors that are the user's
input (exit code 2), and the one-line text of an exception or of an output that cannot be
written.
"""
from __future__ import annotations

import signal

from ..engine.config import ConfigError
from ..engine.export import MissingDependency

USER_ERRORS = (ConfigError, ValueError, KeyError, FileNotFoundError, MissingDependency)


# the signal that stopped the command: SIGTERM is handled like Ctrl-C, with its own exit code
SIGNAL_STATE = {"number": None}


def on_signal(signum, frame):
    SIGNAL_STATE["number"] = signum
    raise KeyboardInterrupt


def stop_code() -> int:
    return 128 + (SIGNAL_STATE["number"] or signal.SIGINT)  # 130 Ctrl-C, 143 SIGTERM


def stop_word() -> str:
    return "terminated (SIGTERM)" if SIGNAL_STATE["number"] == signal.SIGTERM else "interrupted"


def stop_note(text) -> str:
    """A partial result's note, 'interrupted (Ctrl-C) at …', for the signal that came."""
    if SIGNAL_STATE["number"] == signal.SIGTERM:
        return text.replace("interrupted (Ctrl-C)", "terminated (SIGTERM)")
    return text


class RunFailed(Exception):
    """A simulation failed (exit code 3); the message names the run, the time, node and cause."""


def error_text(exc) -> str:
    text = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
    return " ".join(str(text).split())


def os_text(exc) -> str:
    where = f" {exc.filename!r}" if exc.filename else ""
    return f"cannot write{where}: {exc.strerror or error_text(exc)}"
