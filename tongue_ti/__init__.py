"""tongue_ti: a 2D finite-element biomechanical tongue model with Taichi kernels.

After Perrier, Payan, Zandipour & Perkell's model of velar stops: V1-[k]-V2 sequences from
muscle commands alone (Feldman's λ model, tongue–palate contact).  Units everywhere: mm, s, N,
Pa, kg; x grows towards the back of the head, y upwards.

The names below are the API: :func:`simulate` and :func:`simulate_batch` return
:class:`SimulationResult` records, :func:`equilibrium` a settled posture, :func:`sweep` a
parameter sweep's rows; :class:`TongueModel` and :class:`ModelParams` are the model,
:class:`Timing` and :func:`parse_sequence` the control.  The modules:

* :mod:`tongue_ti.model`, :mod:`tongue_ti.results`, :mod:`tongue_ti.control`,
  :mod:`tongue_ti.config` (study files), :mod:`tongue_ti.export` (CSV, EMA, VTK);
* :mod:`tongue_ti.simulate`, :mod:`tongue_ti.engine` (the :class:`Simulator` behind them),
  :mod:`tongue_ti.sweep`;
* :mod:`tongue_ti.measures`, :mod:`tongue_ti.postures`, :mod:`tongue_ti.modes` (damped modes
  and the damping rule), :mod:`tongue_ti.muscles`, :mod:`tongue_ti.geometry`,
  :mod:`tongue_ti.fem` (finite-element entry points on any quad mesh);
* the paper's experiments and claims: :mod:`tongue_ti.paper`, :mod:`tongue_ti.judges`,
  :mod:`tongue_ti.claims`, :mod:`tongue_ti.calibration`, :mod:`tongue_ti.speakers` and
  :mod:`tongue_ti.speechart` (SPEECHart anatomies), :mod:`tongue_ti.stability`,
  :mod:`tongue_ti.sensitivity`;
* :mod:`tongue_ti.figures`, :mod:`tongue_ti.report` (the executed-notebook reports),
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
        raise SystemExit(128 + signum)

    for s in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(s) is not signal.SIG_IGN:  # ignored (nohup, a background job): stays
            signal.signal(s, stop)


_cli_early_signals()
from .control import Timing, parse_sequence
from .model import ModelParams, TongueModel
from .results import SimulationResult
from .runtime import init, reset
from .simulate import (Equilibrium, RunSpec, SimulationDiverged, SimulationInterrupted,
                       Simulator, equilibrium, simulate, simulate_batch)
from .sweep import sweep  # the function; the module is sys.modules["tongue_ti.sweep"]

__version__ = "0.1.0"

__all__ = ["ModelParams", "TongueModel", "SimulationResult", "Simulator", "SimulationDiverged",
           "SimulationInterrupted", "Equilibrium", "RunSpec", "Timing", "equilibrium", "init",
           "parse_sequence", "reset", "simulate", "simulate_batch", "sweep", "__version__"]


def __getattr__(name):  # lazy submodules, so `import tongue_ti` stays light
    import importlib

    if name in ("fem", "geometry", "figures", "kernels", "muscles", "control", "calibration",
                "report", "claims", "config", "export", "cli", "sensitivity", "speechart", "engine",
                "equilibrium_cache", "paper", "measures", "judges", "stability", "mesh",
                "vocal_tract", "geometry_params"):
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'tongue_ti' has no attribute {name!r}")
