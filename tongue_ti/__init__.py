"""tongue_ti: a 2D finite-element biomechanical tongue model with Taichi kernels.

After Perrier, Payan, Zandipour & Perkell's model of velar stops: V1-[k]-V2 sequences from
muscle commands alone (Feldman's λ model, tongue–palate contact).  Units everywhere: mm, s, N,
Pa, kg; x grows towards the back of the head, y upwards.

The names below are the API: :func:`simulate` and :func:`simulate_batch` return
:class:`SimulationResult` records, :func:`equilibrium` a settled posture, :func:`sweep` a
parameter sweep's rows; :class:`TongueModel` and :class:`ModelParams` are the model,
:class:`Timing` and :func:`parse_sequence` the control.  The modules:

* :mod:`tongue_ti.model`, :mod:`tongue_ti.engine.results`, :mod:`tongue_ti.model.control`,
  :mod:`tongue_ti.engine.config` (study files), :mod:`tongue_ti.engine.export` (CSV, EMA, VTK);
* :mod:`tongue_ti.engine.simulate`, :mod:`tongue_ti.engine` (the :class:`Simulator` behind them),
  :mod:`tongue_ti.studies.sweep`;
* :mod:`tongue_ti.paper.measures`, :mod:`tongue_ti.model.postures`, :mod:`tongue_ti.engine.modes` (damped modes
  and the damping rule), :mod:`tongue_ti.model.muscles`, :mod:`tongue_ti.model.geometry`,
  :mod:`tongue_ti.model.fem` (finite-element entry points on any quad mesh);
* the paper's experiments and claims: :mod:`tongue_ti.paper`, :mod:`tongue_ti.paper.judges`,
  :mod:`tongue_ti.paper.claims`, :mod:`tongue_ti.studies.calibration`, :mod:`tongue_ti.studies.speakers` and
  :mod:`tongue_ti.model.speechart` (SPEECHart anatomies), :mod:`tongue_ti.studies.stability`,
  :mod:`tongue_ti.studies.sensitivity`;
* :mod:`tongue_ti.reports.figures`, :mod:`tongue_ti.reports.report` (the executed-notebook reports),
  :mod:`tongue_ti.cli` (the ``tongue-ti`` command);
* :mod:`tongue_ti.errors`: the input errors every entry point raises.

Importing the package starts nothing: Taichi is initialised by :func:`init` (or on first use).
"""


def _cli_early_signals():
    """In the ``tongue-ti`` command only: Ctrl-C or SIGTERM while the package loads (its first
    ~0.2 s) ends it with one line and exit code 130 / 143, not a KeyboardInterrupt traceback;
    tongue_ti.cli.main takes over once it runs.  A program that imports the package keeps its
    own signal handling."""
    import os
    import signal
    import sys

    argv = list(getattr(sys, "orig_argv", ()))
    is_cli = os.path.basename(sys.argv[0] if sys.argv else "") == "tongue-ti" or \
        any(argv[i:i + 2] == ["-m", "tongue_ti.cli"] for i in range(len(argv)))
    if not is_cli:
        return

    def stop(signum, frame):
        word = "terminated (SIGTERM)" if signum == signal.SIGTERM else "interrupted"
        sys.stderr.write(f"tongue-ti: {word} while starting; nothing written\n")
        sys.stderr.flush()
        # nothing is written yet, so nothing to clean up; and a SystemExit raised here can be
        # swallowed when the signal lands in a finalizer (the garbage collector's), after which
        # the command would run on and exit 0
        os._exit(128 + signum)

    for s in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(s) is not signal.SIG_IGN:  # ignored (nohup, a background job): stays
            signal.signal(s, stop)


_cli_early_signals()
from . import _moved

_moved.install()
from .model.control import Timing, parse_sequence
from .model.params import ModelParams, TongueModel
from .engine.results import SimulationResult
from .runtime import init, reset
from .engine.simulate import (Equilibrium, RunSpec, SimulationDiverged, SimulationInterrupted,
                              Simulator, equilibrium, simulate, simulate_batch)
from .studies.sweep import sweep  # the function; the module is tongue_ti.studies.sweep

from .version import __version__  # noqa: E402

__all__ = ["ModelParams", "TongueModel", "SimulationResult", "Simulator", "SimulationDiverged",
           "SimulationInterrupted", "Equilibrium", "RunSpec", "Timing", "equilibrium", "init",
           "parse_sequence", "reset", "simulate", "simulate_batch", "sweep", "__version__"]


_SUBPACKAGES = ("kernels", "model", "engine", "paper", "studies", "reports", "cli")


def __getattr__(name):  # lazy sub-packages, so `import tongue_ti` stays light
    import importlib

    if name in _SUBPACKAGES or name in _moved.MOVED or name in ("errors", "runtime", "templating"):
        return importlib.import_module(f".{name}", __name__)  # (an old path warns)
    raise AttributeError(f"module 'tongue_ti' has no attribute {name!r}")
