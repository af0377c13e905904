"""The ``tongue-ti`` argument parser: the commands, their options and the option types, with
a one-line error for a bad option."""
from __future__ import annotations

import argparse
import math

from ..engine.config import TIMING_ALIASES, TIMING_KEYS
from ..engine.sweep_axes import SWEEP_HELP
from ..engine.simulate import DT_RANGE_S
from ..studies.sweep import DEFAULT_BATCH_SIZE
from .outputs import MAX_OUTPUT_BYTES
from .report import cmd_report
from .simulate import cmd_simulate
from .sweep import cmd_sweep
from .targets import cmd_targets


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error (argparse prints the usage first by default)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def finite_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite; give a finite number")
    return value


def positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def add_model_options(p, *, sequence=True):
    if sequence:
        p.add_argument("sequence", nargs="?",
                       help="V1-k-V2 sequence, e.g. aka, iki, uka (default: the configuration's)")
    p.add_argument("--config", metavar="STUDY.toml",
                   help="study file: [timing], [targets.NAME], [model], [solver] (see "
                        "tongue_ti.engine.config); command-line options override it")
    p.add_argument("--palate", action=argparse.BooleanOptionalAction, default=None,
                   help="with or without the palate (default: with; --no-palate is Figure 14)")
    p.add_argument("--dt-ms", type=finite_float, metavar="MS",
                   help=f"time step in ms ({1e3 * DT_RANGE_S[0]:g}–{1e3 * DT_RANGE_S[1]:g}; "
                        "default 0.5)")
    p.add_argument("--timing", metavar="KEY=MS,...",
                   help="Table I timing in ms, e.g. hold=150,trans=30,k_hold=100; keys: "
                        + ", ".join(TIMING_ALIASES + TIMING_KEYS))
    p.add_argument("--speaker", metavar="FILE.xml",
                   help="a SPEECHart speaker model file: that speaker's tongue and vocal tract "
                        "(default: the shipped tongue); without --targets its targets are the "
                        "shipped ones as fractions of each muscle's rest λ")
    p.add_argument("--targets", metavar="TARGETS.json",
                   help="the five targets from a file of 'python -m tongue_ti.studies.calibration "
                        "--speaker FILE --out TARGETS.json' (or data/targets.json's layout)")
    p.add_argument("--target", action="append", default=[], metavar="NAME=FILE.toml",
                   help="replace target NAME's λ (mm) by a TOML file of 'GGp = 30.5' lines "
                        "(muscles left out keep the shipped λ); repeatable")
    p.add_argument("--k-target", choices=("k_front", "k_back"),
                   help="force the [k] target (default: k_front after [i], else k_back)")
    p.add_argument("--jaw-deg", action="append", default=[], metavar="[TARGET=]DEG",
                   help="jaw rotation about the condyle, degrees (positive opens): DEG held "
                        "from the start, or TARGET=DEG per target (a, k, V1, C, V2; repeatable; "
                        "ramped with λ, a target not named at 0), e.g. --jaw-deg a=6 --jaw-deg k=3")
    p.add_argument("--hyoid-mm", action="append", default=[], metavar="[TARGET=]DX,DY",
                   help="hyoid offset (dx, dy) mm, x backwards, y up: held, or per target as "
                        "--jaw-deg, e.g. --hyoid-mm 0,-2 or --hyoid-mm a=0,-2")
    p.add_argument("--motion-ramp", choices=("linear", "cosine"),
                   help="how the jaw and hyoid move between targets: linear as λ (default) or "
                        "along a half cosine (SPEECHart's)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="any model or solver parameter (tongue_ti.ModelParams field), e.g. "
                        "E_max_pa=1.2e5 or F_sat_n=2.8,2.8,0.8,2.8,1,1,1; repeatable")
    p.add_argument("--quiet", action="store_true", help="no summary and no progress bar")


SCHEDULER_HELP = ("tcp://HOST:PORT (a running 'dask scheduler') or local:N (a local Dask cluster "
                  "of N worker processes)")


def scheduler_option(text):
    import re

    m = re.fullmatch(r"local:(\d+)", text)
    if m:
        if not 1 <= int(m.group(1)) <= 1024:
            raise argparse.ArgumentTypeError(f"{text!r}: N of local:N must be 1 to 1024")
        return text
    m = re.fullmatch(r"(tcp|tls)://([A-Za-z0-9.\-_]+|\[[0-9A-Fa-f:.]+\]):(\d+)", text)
    if not m:
        raise argparse.ArgumentTypeError(f"{text!r} is not a scheduler: give {SCHEDULER_HELP}")
    if not 1 <= int(m.group(3)) <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r}: the port must be 1 to 65535")
    return text


def build_parser() -> argparse.ArgumentParser:
    from ..version import __version__

    ap = Parser(prog="tongue-ti", description="2D finite-element tongue model (Perrier et al.): "
                 "simulate V1-[k]-V2 sequences, sweep parameters, render the reports.")
    ap.add_argument("--version", action="version", version=f"tongue_ti {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)

    p = sub.add_parser("simulate", help="simulate one sequence and print its measures",
                       description="Simulate one V1-[k]-V2 sequence from the settled V1 posture; "
                       "print closure, slides, loop orientation, peak forces and penetration.")
    add_model_options(p)
    p.add_argument("--out", metavar="RESULT.npz", help="save the whole result (exact arrays)")
    p.add_argument("--csv", metavar="DIR", help="write DIR/<seq>.csv (time series: tracked nodes, "
                   "muscle forces and λ, contact) and DIR/<seq>_ema.csv (virtual EMA sensors T1–T4)")
    p.add_argument("--ema-rate", type=finite_float, metavar="HZ",
                   help="resample the EMA file to HZ (default: the 1000 Hz record rate)")
    p.add_argument("--vtk", metavar="DIR|FILE.xdmf", help="ParaView export: DIR/<seq>.pvd + .vtu "
                   "frames, or one .xdmf file (needs meshio: pip install 'tongue_ti[export]')")
    p.add_argument("--vtk-every", type=positive_int, default=1, metavar="N",
                   help="write every N-th 1 ms record to VTK/XDMF (default 1)")
    p.add_argument("--plot", metavar="FILE.png", help="Figures 6–9 style trajectory plot "
                   "(.png, .pdf, .svg)")
    p.add_argument("--animate", metavar="FILE.gif|FILE.html", help="animation of the run")
    p.add_argument("--keep-partial", action="store_true",
                   help="when the run fails, write the records before the failure to the "
                        "requested outputs, named NAME.partial.* (exit code 3 all the same)")
    p.add_argument("--allow-large-output", action="store_true",
                   help=f"write an output estimated above {MAX_OUTPUT_BYTES // 2 ** 20} MiB "
                        "(e.g. a high --ema-rate)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("sweep", help="batched parameter sweep, one CSV row per run",
                       description="Run a grid of simulations (the Cartesian product of the "
                       "--param axes) in batches; write one CSV row per run with the simulate "
                       "summary measures. " + "--param: " + SWEEP_HELP + ".")
    add_model_options(p)
    p.add_argument("--param", action="append", default=[], metavar="NAME=START:STOP:COUNT",
                   help="a swept quantity (repeatable; see above), e.g. k_back.GGp=-4:4:9")
    p.add_argument("--out", metavar="SWEEP.csv", help="output CSV (default <seq>_sweep.csv)")
    p.add_argument("--batch-size", type=positive_int, default=DEFAULT_BATCH_SIZE, metavar="N",
                   help=f"simulations per batched launch (default {DEFAULT_BATCH_SIZE}; larger on "
                        "a GPU); on a Dask cluster, one task each")
    p.add_argument("--scheduler", type=scheduler_option, metavar="tcp://HOST:PORT|local:N",
                   help="run the batches on a Dask cluster: " + SCHEDULER_HELP + "; needs pip "
                        "install 'tongue_ti[distributed]'")
    p.add_argument("--fail-on-warning", action="store_true",
                   help="exit with code 3 when a run failed or gave a warning (a folded element, "
                        "unconverged Newton steps); the CSV is written all the same")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("report", help="execute the report notebooks (what 'make report' runs)",
                       description="Execute the report notebooks into HTML pages "
                       "(tongue_ti.reports.report).")
    p.add_argument("--out", default="reports", metavar="DIR", help="output folder (default reports)")
    p.add_argument("--only", action="append", metavar="NAME",
                   help="only this report (name or prefix, e.g. fig06); repeatable")
    p.add_argument("--quick", action="store_true", help="quick mode: small, fast runs")
    p.add_argument("--quiet", action="store_true", help="only errors")
    p.add_argument("--list", action="store_true", help="list the reports and exit")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("targets", help="list the targets' λ and their equilibrium landmarks",
                       description="List every target's λ per muscle and, unless "
                       "--no-equilibrium, the settled posture's landmarks (dorsum top, tracked "
                       "nodes, penetration, main muscle forces).")
    add_model_options(p, sequence=False)
    p.add_argument("--no-equilibrium", action="store_true",
                   help="only the λ table (no simulation)")
    p.set_defaults(func=cmd_targets)
    return ap
