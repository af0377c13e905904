"""The ``tongue-ti`` command: simulate, sweep, report and targets.

``tongue-ti simulate aka --out aka.npz --csv out/ --plot aka.png`` runs one V1-[k]-V2 sequence
and prints its measures; ``tongue-ti sweep aka --param k_back.GGp=-4:4:9`` runs a batched
parameter study into one CSV row per run; ``tongue-ti report`` renders the reports (what
``make report`` runs); ``tongue-ti targets`` lists the targets' λ and their equilibria.

Every input is checked before anything runs; a bad one gives one line on stderr that names the
problem and the fix, exit code 2, and no file.  Results are written under temporary names and
moved into place only when all of them are complete; each gets its effective configuration
beside it (``<name>.config.toml``, which ``--config`` reads back).  Set ``TONGUE_TI_DEBUG=1`` to
get the traceback instead of the one-line message.

Exit codes: 0 done (a result that should not be trusted everywhere, e.g. a folded element, is
written with a one-line warning on stderr), 1 a report page failed, 2 bad input (or an output
that cannot be written), 3 the simulation failed (one line: the run, the time, the node and the
cause; ``sweep --fail-on-warning`` also when a run failed or warned), 130 interrupted (Ctrl-C),
143 terminated (SIGTERM, as batch schedulers send: handled like Ctrl-C).
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
import warnings
from pathlib import Path

from .config import (SWEEP_HELP, TIMING_ALIASES, TIMING_KEYS, Config, ConfigError, _check_param,
                     config_from_result, read_target_file, sweep_runs, validate_simulate_kwargs)
from .errors import CacheWarning, QualityWarning
from .export import MissingDependency, OutputStage, signals_deferred
from .simulate import DT_RANGE_S, SimulationDiverged, SimulationInterrupted

PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")
ANIMATION_SUFFIXES = (".gif", ".html", ".htm")
USER_ERRORS = (ConfigError, ValueError, KeyError, FileNotFoundError, MissingDependency)
# a file the CLI writes beyond this size needs --allow-large-output (estimated before the run)
MAX_OUTPUT_BYTES = 100 * 2 ** 20
EMA_ROW_BYTES = 9 * 19  # time + 4 sensors x (x, y) as exact float text


# the signal that stopped the command: SIGTERM is handled like Ctrl-C, with its own exit code
_SIGNAL = {"number": None}


def _on_signal(signum, frame):
    _SIGNAL["number"] = signum
    raise KeyboardInterrupt


def _stop_code() -> int:
    return 128 + (_SIGNAL["number"] or signal.SIGINT)  # 130 Ctrl-C, 143 SIGTERM


def _stop_word() -> str:
    return "terminated (SIGTERM)" if _SIGNAL["number"] == signal.SIGTERM else "interrupted"


def _stop_note(text) -> str:
    """A partial result's note, 'interrupted (Ctrl-C) at …', for the signal that came."""
    if _SIGNAL["number"] == signal.SIGTERM:
        return text.replace("interrupted (Ctrl-C)", "terminated (SIGTERM)")
    return text


class RunFailed(Exception):
    """A simulation failed (exit code 3); the message names the run, the time, node and cause."""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (argparse prints the usage first by default)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _finite_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite; give a finite number")
    return value


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


# ============================================================================================
# progress on a terminal
# ============================================================================================
class Progress:
    """A tqdm bar on stderr, drawn only when ``enabled`` (stderr is a terminal, no --quiet).

    ``total`` None (or 0): one long call, a status line without a bar. :meth:`update` takes the
    count done so far, :meth:`write` prints a line above the bar, :meth:`clear` removes it.
    """

    def __init__(self, total, label, enabled, stream=None, unit="it"):
        from tqdm import tqdm

        self.enabled, self.done = enabled, 0
        self._bar = tqdm(total=total or None, desc=label, unit=unit, disable=not enabled,
                         file=stream or sys.stderr, leave=False, dynamic_ncols=True,
                         bar_format=None if total else "{desc} …")

    def update(self, done, note=""):
        self.done = done
        if not self.enabled:
            return
        self._bar.n = done
        self._bar.set_postfix_str(note, refresh=False)
        self._bar.refresh()

    def write(self, line, stream=None):
        """Print a line above the bar (on stdout unless ``stream``)."""
        from tqdm import tqdm

        stream = stream or sys.stdout
        tqdm.write(line, file=stream)
        stream.flush()

    def clear(self):
        """Remove the bar (for good: the command is done with it)."""
        self._bar.close()


def _progress_enabled(args) -> bool:
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


# ============================================================================================
# options shared by simulate, sweep and targets
# ============================================================================================
def _add_model_options(p, *, sequence=True):
    if sequence:
        p.add_argument("sequence", nargs="?",
                       help="V1-k-V2 sequence, e.g. aka, iki, uka (default: the configuration's)")
    p.add_argument("--config", metavar="STUDY.toml",
                   help="study file: [timing], [targets.NAME], [model], [solver] (see "
                        "tongue_ti.config); command-line options override it")
    p.add_argument("--palate", action=argparse.BooleanOptionalAction, default=None,
                   help="with or without the palate (default: with; --no-palate is Figure 14)")
    p.add_argument("--dt-ms", type=_finite_float, metavar="MS",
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
                   help="the five targets from a file of 'python -m tongue_ti.calibration "
                        "--speaker FILE --out TARGETS.json' (or data/targets.json's layout)")
    p.add_argument("--target", action="append", default=[], metavar="NAME=FILE.toml",
                   help="replace target NAME's λ (mm) by a TOML file of 'GGp = 30.5' lines "
                        "(muscles left out keep the shipped λ); repeatable")
    p.add_argument("--k-target", choices=("k_front", "k_back"),
                   help="force the [k] target (default: k_front after [i], else k_back)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="any model or solver parameter (tongue_ti.ModelParams field), e.g. "
                        "E_max_pa=1.2e5 or F_sat_n=2.8,2.8,0.8,2.8,1,1,1; repeatable")
    p.add_argument("--quiet", action="store_true", help="no summary and no progress bar")


def _parse_pairs(text, option, example):
    pairs = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ConfigError(f"{option} {text!r}: expected KEY=VALUE pairs separated by commas, "
                              f"e.g. {example}")
        if key.strip() in pairs:
            raise ConfigError(f"{option} {text!r}: {key.strip()} is given twice; give it once")
        pairs[key.strip()] = value.strip()
    return pairs


def _timing_option(text):
    if not text:
        return {}
    out = {}
    valid = TIMING_ALIASES + TIMING_KEYS
    for key, value in _parse_pairs(text, "--timing", "hold=150,trans=30").items():
        if key not in valid:
            raise ConfigError(f"--timing: unknown key {key!r}; valid: {', '.join(valid)}")
        try:
            number = float(value)
        except ValueError:
            raise ConfigError(f"--timing {key}={value!r}: not a number of ms") from None
        if not math.isfinite(number) or number < 0:
            raise ConfigError(f"--timing {key}={value}: give a finite duration >= 0 ms")
        out[key] = number
    from .control import TIMING_ALIASES as SETS

    for short, names in SETS.items():  # e.g. hold=100 with v1_hold_ms=200: which one is meant?
        for name in names:
            if short in out and name in out and out[short] != out[name]:
                raise ConfigError(f"--timing {text!r}: {short}={out[short]:g} sets {name} and "
                                  f"{name}={out[name]:g} contradicts it; give one of them")
    return out


def _set_option(items):
    from .config import PARAM_DEFAULTS

    params = {}
    for item in items:
        name, sep, value = (s.strip() for s in item.partition("="))
        if not sep or not name:
            raise ConfigError(f"--set {item!r}: expected NAME=VALUE, e.g. --set E_max_pa=1.2e5")
        if name not in PARAM_DEFAULTS:
            raise ConfigError(f"--set: unknown model parameter {name!r}; valid: "
                              + ", ".join(PARAM_DEFAULTS))
        if name in params:
            raise ConfigError(f"--set {name}= is given twice; give it once")
        default = PARAM_DEFAULTS[name]
        if isinstance(default, (str, bool)):  # booleans as true/false
            parsed = value
        else:
            try:
                parsed = [float(v) for v in value.split(",")] if isinstance(default, tuple) \
                    else float(value)
            except ValueError:
                raise ConfigError(f"--set {name}={value!r}: not a number") from None
        params[name] = _check_param(name, parsed, "--set")
    return params


def _target_options(items, base=None):
    targets, seen = {}, {}
    for item in items:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise ConfigError(f"--target {item!r}: expected NAME=FILE.toml, e.g. "
                              "--target k_back=my_k.toml")
        if name in targets:
            raise ConfigError(f"--target {name}= is given twice ({seen[name]!r} and {path!r}); "
                              "put the target's λ in one file")
        targets[name] = read_target_file(path, name, base=base)
        seen[name] = path
    return targets


def build_config(args) -> Config:
    """The study configuration: the --config file, then the command-line options on top."""
    base = Config.from_file(args.config) if args.config else Config()
    speaker, targets_file = getattr(args, "speaker", None), getattr(args, "targets", None)
    if speaker is not None:
        from .config import speaker_model

        if Path(speaker).is_dir():
            models = sorted(p.name for p in Path(speaker).glob("*_model.xml"))
            raise ConfigError(f"--speaker {speaker!r} is a directory; give the speaker's model "
                              "file itself (*_model.xml)"
                              + (f", e.g. one of {', '.join(models[:5])} in it" if models else
                                 "; it holds no *_model.xml file"))
        if not Path(speaker).is_file():
            raise ConfigError(f"--speaker {speaker!r}: file not found; give a SPEECHart model "
                              "file (*_model.xml, e.g. av_model.xml of the SPEECHart demo speakers)")
        speaker_model(speaker)  # a file that is not a speaker model fails here, naming the field
    if targets_file is not None:
        from .control import target_document

        target_document(targets_file)  # names the file and what is wrong with it
    if speaker or targets_file:
        base = base.merged(speaker=speaker, targets_file=targets_file)
    params = _set_option(args.set)
    if args.dt_ms is not None:
        lo, hi = (1e3 * x for x in DT_RANGE_S)
        if not lo <= args.dt_ms <= hi:
            raise ConfigError(f"--dt-ms {args.dt_ms:g} is outside the range the integrator "
                              f"handles: {lo:g}–{hi:g} ms")
        if "dt_s" in params and params["dt_s"] != args.dt_ms * 1e-3:
            raise ConfigError(f"--dt-ms {args.dt_ms:g} and --set dt_s={params['dt_s']:g} give "
                              "two time steps; give one of them")
        params["dt_s"] = args.dt_ms * 1e-3
    return base.merged(sequence=getattr(args, "sequence", None), palate=args.palate,
                       k_target=args.k_target, timing=_timing_option(args.timing),
                       targets=_target_options(args.target, base.base_targets()),
                       params=params)


def _check_file_output(path, suffixes, option):
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        raise ConfigError(f"{option} {str(path)!r}: the file name must end in "
                          f"{' or '.join(suffixes)}")
    _check_folder(path.parent, option, path)
    if path.is_dir():
        raise ConfigError(f"{option} {str(path)!r} is a directory; give a file name")
    return path


def _check_folder(folder, option, path):
    folder = Path(folder) if str(folder) else Path(".")
    if not folder.is_dir():
        raise ConfigError(f"{option} {str(path)!r}: directory {str(folder)!r} does not exist; "
                          "create it first")
    if not os.access(folder, os.W_OK):
        raise ConfigError(f"{option} {str(path)!r}: directory {str(folder)!r} is not writable")


def _check_dir_output(path, option):
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{option} {str(path)!r} exists and is not a directory")
    existing = next((p for p in [path, *path.parents] if p.exists()), Path("."))
    if not existing.is_dir():
        raise ConfigError(f"{option} {str(path)!r}: {str(existing)!r} is a file, not a directory")
    if not os.access(existing, os.W_OK):
        raise ConfigError(f"{option} {str(path)!r}: {str(existing)!r} is not writable")
    return path


def _check_collisions(files, folders=()):
    """Refuse, before the run, outputs that would collide: ``files`` [(option, path, shared)]
    (``shared``: a configuration file several outputs may write, with the same text),
    ``folders`` [(option, path)] the command creates or fills.  Two outputs on one path, a
    directory where a file goes, or a file output used as another's folder are ConfigErrors."""
    seen = {}
    for option, path, shared in files:
        key = os.path.abspath(path)
        if key in seen and not (shared and seen[key][1]):
            raise ConfigError(f"{option} and {seen[key][0]} would both write {str(path)!r}; "
                              "give them different names")
        seen.setdefault(key, (option, shared))
        if Path(path).is_dir():
            raise ConfigError(f"{option}: {str(path)!r}, an output of this run, is a directory; "
                              "remove it or choose another name")
    dirs = {os.path.abspath(p): o for o, p in folders}
    for key, (option, _) in seen.items():
        if key in dirs:
            raise ConfigError(f"{dirs[key]} {key!r} is also the file {option} writes; give "
                              "them different names")
        inside = next((k for k in [*seen, *dirs] if k.startswith(key + os.sep)), None)
        if inside is not None:
            other = dirs.get(inside) or seen[inside][0]
            raise ConfigError(f"{option} writes the file {key!r}, which {other} needs as a "
                              "directory; give them different names")
    return seen


def _config_header(argv, sequence, command="simulate"):
    from . import __version__

    cmd = "tongue-ti " + " ".join(argv) if argv is not None else "tongue-ti"
    return (f"Effective configuration of a tongue_ti {__version__} run of [{sequence}].\n"
            f"Written by: {cmd}\n"
            f"Run it again: tongue-ti {command} --config THIS_FILE")


def _effective_config(result) -> Config:
    from dataclasses import replace

    from .control import parse_sequence

    cfg = config_from_result(result.config)
    if cfg.k_target == parse_sequence(cfg.sequence).consonant_target:
        cfg = replace(cfg, k_target=None)  # the default: keep the file reusable for other V1
    return cfg


def _config_path(path: Path) -> Path:
    return path.with_name(path.stem + ".config.toml")


# ============================================================================================
# simulate
# ============================================================================================
def _fmt(x, spec="+.2f", unit=""):
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) \
        else f"{x:{spec}}{unit}"


def format_summary(result, wall_s=None) -> str:
    from .muscles import MUSCLES

    row = result.summary_row()
    sim_ms = 1e3 * float(result.time_s[-1])
    speaker = result.config.get("speaker")
    who = f"speaker {Path(speaker).stem.removesuffix('_model')}  " if speaker else ""
    head = (f"[{result.sequence}]  {who}palate {'on' if result.palate else 'off'}  "
            f"dt {1e3 * result.dt_s:g} ms  {sim_ms:.0f} ms simulated")
    if wall_s is not None:
        head += f" in {wall_s:.1f} s"
    lines = [head]
    if math.isfinite(row["closure_onset_ms"]):
        lines.append(f"closure            {row['closure_onset_ms']:.1f} – "
                     f"{row['closure_release_ms']:.1f} ms ({row['closure_duration_ms']:.1f} ms)")
    else:
        lines.append("closure            none (no dorsal node touched the palate)")
    lines.append("slide during closure (x: + is backward)   slide x    slide y    forward   loop")
    for j, node in enumerate(result.tracked_nodes):
        k = j + 1
        lines.append(f"  node {k} (mesh node {int(node):3d})"
                     f"{'':17}{_fmt(row[f'node{k}_slide_x_mm']):>7} mm "
                     f"{_fmt(row[f'node{k}_slide_y_mm']):>7} mm "
                     f"{_fmt(row[f'node{k}_forward_slide_mm']):>7} mm  {row[f'node{k}_loop']}")
    lines.append("peak muscle force  " + "  ".join(
        f"{m} {row[f'{m}_peak_force_n']:.2f}" for m in MUSCLES) + " N")
    lines.append(f"max penetration    {row['max_penetration_mm']:.3f} mm "
                 f"(oscillation {row['penetration_oscillation_mm']:.3f} mm)")
    worst = result.stats.get("worst_jacobian_ratio")
    if worst is not None:
        lines.append(f"mesh               smallest Gauss-point det J / rest {worst:.2f} "
                     f"(element {int(result.stats['worst_jacobian_element'])}, "
                     f"{1e3 * float(result.stats['worst_jacobian_time_s']):.0f} ms)"
                     + ("  FOLDED: the tissue near it is not trustworthy" if worst <= 0 else ""))
    return "\n".join(lines)


def _num(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def run_name(cfg, values=None) -> str:
    """The run as a user named it: ``[aka]`` and what differs from the defaults, e.g.
    ``[aka] (no palate, trans=0 ms, k_back.STY=70 mm)``, or the swept ``values`` of a sweep run."""
    from dataclasses import asdict

    from .control import Timing

    if values is not None:
        parts = [f"{c}={_num(v)}" for c, v in values.items()]
    else:
        parts = [f"speaker {Path(cfg.speaker).stem.removesuffix('_model')}"] if cfg.speaker else []
        parts += [] if cfg.palate else ["no palate"]
        if cfg.k_target:
            parts.append(f"k_target={cfg.k_target}")
        default_timing = asdict(Timing())
        parts += [f"{k.removesuffix('_ms')}={v:g} ms" for k, v in asdict(cfg.timing).items()
                  if v != default_timing[k]]
        shipped = cfg.base_targets()
        for name, table in cfg.targets.items():
            parts += [f"{name}.{m}={v:g} mm" for m, v in table.items() if v != shipped[name][m]]
        for k, v in cfg.params.items():
            parts.append(f"dt {1e3 * v:g} ms" if k == "dt_s" else
                         f"{k}={','.join(map(_num, v)) if isinstance(v, tuple) else _num(v)}")
    return f"[{cfg.sequence}]" + (f" ({', '.join(parts)})" if parts else "")


def _warn(command, text, bar=None):
    line = f"tongue-ti {command}: warning: {text}"
    if bar is not None:
        bar.write(line, stream=sys.stderr)
    else:
        print(line, file=sys.stderr, flush=True)


def _check_ema_size(args, cfg):
    """--ema-rate needs --csv, and its file must stay under MAX_OUTPUT_BYTES unless
    --allow-large-output (checked before the run)."""
    if args.ema_rate is None:
        return
    if args.ema_rate <= 0:
        raise ConfigError(f"--ema-rate {args.ema_rate:g}: give a sample rate > 0 Hz")
    if not args.csv:
        raise ConfigError(f"--ema-rate {args.ema_rate:g} resamples the EMA file of --csv DIR; "
                          "give --csv DIR too")
    rows = cfg.timing.total_ms * 1e-3 * args.ema_rate + 1
    size = rows * EMA_ROW_BYTES
    if size > MAX_OUTPUT_BYTES and not args.allow_large_output:
        limit = (MAX_OUTPUT_BYTES / EMA_ROW_BYTES - 1) / (cfg.timing.total_ms * 1e-3)
        raise ConfigError(f"--ema-rate {args.ema_rate:g} Hz would write about "
                          f"{size / 2 ** 20:.0f} MiB of EMA samples ({rows:.0f} rows); the limit "
                          f"is {MAX_OUTPUT_BYTES / 2 ** 20:g} MiB (about {limit:.0f} Hz for this "
                          f"run): give a lower rate or --allow-large-output")


def _partial_path(path: Path) -> Path:
    """r.npz -> r.partial.npz: the mark of a file that holds the records before a failure."""
    return path.with_name(f"{path.stem}.partial{path.suffix}")


def cmd_simulate(args) -> int:
    from .export import require_meshio
    from .simulate import simulate_batch

    cfg = build_config(args)
    kwargs = cfg.simulate_kwargs()
    validate_simulate_kwargs(kwargs)
    # outputs are checked before the run, so a bad path costs no simulation
    out = _check_file_output(args.out, (".npz",), "--out") if args.out else None
    plot = _check_file_output(args.plot, PLOT_SUFFIXES, "--plot") if args.plot else None
    anim = _check_file_output(args.animate, ANIMATION_SUFFIXES, "--animate") if args.animate else None
    csv_dir = _check_dir_output(args.csv, "--csv") if args.csv else None
    vtk = None
    if args.vtk:
        require_meshio()
        vtk = (_check_file_output(args.vtk, (".xdmf",), "--vtk") if args.vtk.lower().endswith(".xdmf")
               else _check_dir_output(args.vtk, "--vtk"))
    _check_ema_size(args, cfg)
    if args.vtk_every < 1:
        raise ConfigError("--vtk-every must be >= 1")
    _check_simulate_collisions(args, cfg, out, plot, anim, csv_dir, vtk)
    name = run_name(cfg)

    status = Progress(None, f"simulating [{cfg.sequence}]", _progress_enabled(args))
    status.update(0)
    t0 = time.perf_counter()
    interrupted = False
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", QualityWarning)  # said below, naming the run
            result = simulate_batch([kwargs], on_failure="return")[0]
    except SimulationInterrupted as stop:
        # Ctrl-C: the records before it are a partial result (kept with --keep-partial)
        if not args.keep_partial or stop.partial[0] is None:
            raise KeyboardInterrupt from None
        result, interrupted = stop.partial[0], True
        result.stats["failure"] = _stop_note(str(result.stats.get("failure", "")))
        out, plot, anim = (_partial_path(p) if p else None for p in (out, plot, anim))
        if vtk is not None and vtk.suffix.lower() == ".xdmf":
            vtk = _partial_path(vtk)
    finally:
        status.clear()
    wall = time.perf_counter() - t0
    failure = result if isinstance(result, SimulationDiverged) else None
    if failure is not None:
        if not args.keep_partial:
            raise RunFailed(f"{name} failed: {failure.reason}; nothing written (--keep-partial "
                            "writes the records up to the failure)")
        if failure.partial is None:
            raise RunFailed(f"{name} failed: {failure.reason}; nothing written: it failed before "
                            "its first record")
        result = failure.partial
        out, plot, anim = (_partial_path(p) if p else None for p in (out, plot, anim))
        if vtk is not None and vtk.suffix.lower() == ".xdmf":
            vtk = _partial_path(vtk)

    header = _config_header(args.argv, result.sequence)
    if failure is not None:
        header += (f"\nPartial result: the run failed at t = {result.failed_at_ms:.2f} ms "
                   f"({failure.reason})")
    elif interrupted:
        header += f"\nPartial result: {result.stats['failure']}"
    config_text = _effective_config(result).to_toml(header)
    made = [d for d in (csv_dir, vtk if vtk is not None and vtk.suffix.lower() != ".xdmf" else None)
            if d is not None and not d.exists()]
    try:
        written, n_vtu = _write_simulate_outputs(args, result, config_text, out, csv_dir, vtk,
                                                 plot, anim)
    except BaseException:
        for d in reversed(made):  # folders this run created stay only when filled
            if d.is_dir() and not any(d.iterdir()):
                d.rmdir()
        raise
    files = ", ".join(str(p) for p in written) + (f" (+ {n_vtu} .vtu frames)" if n_vtu else "")
    if interrupted:
        print(f"tongue-ti simulate: {name} {result.stats['failure']}; kept the "
              f"{len(result.time_s)} records before it in {files or 'no file (give --out or --csv)'}",
              file=sys.stderr)
        return _stop_code()
    if failure is not None:
        raise RunFailed(f"{name} failed: {failure.reason}; kept the {len(result.time_s)} records "
                        f"up to the failure in {files or 'no file (give --out or --csv)'}")
    if not args.quiet:
        print(format_summary(result, wall))
        if written:
            print("wrote " + files)
    if not result.ok:
        _warn("simulate", f"{name}: " + "; ".join(result.quality_warnings())
              + "; treat the result with care")
    return 0


def _check_simulate_collisions(args, cfg, out, plot, anim, csv_dir, vtk):
    """Every file simulate may write (the partial names too, with --keep-partial), checked for
    collisions before the run."""
    from .control import parse_sequence

    seq = parse_sequence(cfg.sequence, cfg.k_target).text
    files, folders = [], []
    for tag in ("", ".partial") if args.keep_partial else ("",):
        def file(option, path, config=True):
            files.append((option, path, False))
            if config:
                files.append((option, _config_path(path), True))

        part = (lambda p: _partial_path(p)) if tag else (lambda p: p)
        for option, path in (("--out", out), ("--plot", plot), ("--animate", anim)):
            if path is not None:
                file(option, part(path))
        if csv_dir is not None:
            file("--csv", csv_dir / f"{seq}{tag}.csv")
            file("--csv", csv_dir / f"{seq}_ema{tag}.csv", config=False)
        if vtk is not None and vtk.suffix.lower() == ".xdmf":
            file("--vtk", part(vtk))
        elif vtk is not None:
            file("--vtk", vtk / f"{seq}{tag}.pvd")
    folders += [("--csv", csv_dir)] if csv_dir is not None else []
    if vtk is not None and vtk.suffix.lower() != ".xdmf":
        folders.append(("--vtk", vtk))
    _check_collisions(files, folders)


def _write_simulate_outputs(args, result, config_text, out, csv_dir, vtk, plot, anim):
    from .export import write_csv, write_ema_csv, write_vtk, write_xdmf

    tag = ".partial" if result.partial else ""
    with OutputStage() as stage:
        configs = []

        def beside(path):
            cpath = _config_path(path)
            if cpath not in configs:
                configs.append(cpath)
                stage.path(cpath).write_text(config_text, encoding="utf-8")

        if out:
            result.save(stage.path(out))
            beside(out)
        for folder in (csv_dir, vtk if vtk is not None and vtk.suffix.lower() != ".xdmf" else None):
            if folder is not None:
                folder.mkdir(parents=True, exist_ok=True)
        if csv_dir is not None:
            write_csv(result, csv_dir / f"{result.sequence}{tag}.csv", stage=stage)
            write_ema_csv(result, csv_dir / f"{result.sequence}_ema{tag}.csv",
                          sample_rate_hz=args.ema_rate, stage=stage)
            beside(csv_dir / f"{result.sequence}{tag}.csv")
        if vtk is not None:
            if vtk.suffix.lower() == ".xdmf":
                write_xdmf(result, vtk, every=args.vtk_every, stage=stage)
                beside(vtk)
            else:
                pvd = write_vtk(result, vtk, stem=f"{result.sequence}{tag}", every=args.vtk_every,
                                stage=stage)
                beside(pvd)
        if plot:
            from .figures import figure_vcv_trajectories

            figure_vcv_trajectories(result).savefig(stage.path(plot), dpi=120)
            beside(plot)
        if anim:
            from .figures import animate_sequence

            animate_sequence(result, stage.path(anim))
            beside(anim)
        written = [p for p in stage.finals if p.suffix != ".vtu"]
        return written, len(stage.finals) - len(written)


# ============================================================================================
# sweep
# ============================================================================================
def _sweep_out(args, cfg) -> Path:
    """--out, else the [sweep] out of the --config file (a rerun from a sweep's own config
    writes to the same file), else <seq>_sweep.csv."""
    if args.out:
        return Path(args.out)
    if cfg.sweep_out and args.config:
        return Path(args.config).parent / cfg.sweep_out
    return Path(f"{cfg.sequence}_sweep.csv")


def _write_sweep(out, rows, sweep_cfg, header):
    """The sweep CSV (run, swept values, status and quality, the summary measures, warning,
    error) and its configuration beside it, moved into place together."""
    from .sweep import write_rows

    with OutputStage() as stage:
        with open(stage.path(out), "w", newline="", encoding="utf-8") as fh:
            write_rows(fh, rows)
        stage.path(_config_path(out)).write_text(sweep_cfg.to_toml(header), encoding="utf-8")


SCHEDULER_HELP = ("tcp://HOST:PORT (a running 'dask scheduler') or local:N (a local Dask cluster "
                  "of N worker processes)")


def _scheduler_option(text):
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


def _require_distributed():
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise MissingDependency("--scheduler needs dask.distributed, which is not installed: "
                                "pip install 'tongue_ti[distributed]'") from None


class _Cluster:
    """The Dask client of --scheduler (None without it), closed (and a local cluster shut
    down) on leaving."""

    def __init__(self, scheduler):
        self.scheduler, self.client, self.cluster = scheduler, None, None

    def __enter__(self):
        if self.scheduler is None:
            return None
        from distributed import Client, LocalCluster

        if self.scheduler.startswith("local:"):
            self.cluster = LocalCluster(n_workers=int(self.scheduler[6:]), threads_per_worker=1,
                                        processes=True, dashboard_address=":0")
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(self.scheduler)
            except (OSError, TimeoutError) as exc:
                raise ConfigError(f"cannot reach a Dask scheduler at {self.scheduler} ("
                                  f"{_message(exc)}); start one with 'dask scheduler', or use "
                                  "--scheduler local:N") from None
        return self.client

    def __exit__(self, *exc):
        for thing in (self.client, self.cluster):
            if thing is not None:
                thing.close()
        return False

    def where(self) -> str:
        if self.scheduler is None:
            return ""
        if self.cluster is not None:
            return f" on {self.scheduler[6:]} local Dask workers"
        return f" on the Dask cluster at {self.scheduler}"


class _RowJournal:
    """A sweep's finished rows on disk as they come, in ``path`` (NAME.partial.csv) with its
    configuration beside it: a disk that fills up, or a kill, before the end keeps them.  A row
    that brings a new column rewrites the file (atomically); the others are appended.  A write
    that fails is undone (the file keeps whole rows) and recorded in ``error``; the sweep goes
    on."""

    def __init__(self, path, config_text):
        self.path, self.config_text = path, config_text
        self.rows, self.columns, self.kept, self.error = [], None, 0, None

    def add(self, rows):
        from .sweep import table_columns, write_rows

        self.rows += rows
        columns = table_columns(self.rows)
        try:
            if columns != self.columns or self.kept == 0 or not self.path.is_file():
                with OutputStage() as stage:
                    with open(stage.path(self.path), "w", newline="", encoding="utf-8") as fh:
                        write_rows(fh, self.rows, columns)
                    stage.path(_config_path(self.path)).write_text(self.config_text,
                                                                    encoding="utf-8")
                self.columns = columns
            else:
                size = self.path.stat().st_size
                try:
                    with signals_deferred(), open(self.path, "a", newline="",
                                                  encoding="utf-8") as fh:
                        write_rows(fh, self.rows[self.kept:], columns, header=False)
                except BaseException:
                    os.truncate(self.path, size)  # whole rows only (frees the space it took)
                    raise
            self.kept, self.error = len(self.rows), None
        except OSError as exc:  # a full disk names no file: this is the one
            self.error = exc if exc.filename else OSError(exc.errno, exc.strerror, str(self.path))

    def remove(self):
        """Delete the journal (the sweep's table is written); one that cannot be deleted only
        stays behind."""
        with signals_deferred():
            for p in (self.path, _config_path(self.path)):
                try:
                    p.unlink(missing_ok=True)
                except OSError:
                    pass

    def where(self) -> str:
        """Where the finished rows are, for a message."""
        if self.kept:
            rows = "row is" if self.kept == 1 else "rows are"
            return (f"the {self.kept} finished {rows} in {self.path} (with "
                    f"{_config_path(self.path)})")
        return "no finished row could be kept"


def _os_text(exc) -> str:
    where = f" {exc.filename!r}" if exc.filename else ""
    return f"cannot write{where}: {exc.strerror or _message(exc)}"


def cmd_sweep(args) -> int:
    from .sweep import chunks, iter_chunk_rows, not_run_row

    cfg = build_config(args)
    if cfg.sequence is None:
        raise ConfigError("no sequence given: e.g. 'tongue-ti sweep aka --param k_back.GGp=-4:4:9'")
    runs = sweep_runs(cfg, list(cfg.sweep) + list(args.param))  # checks every point first
    out = _sweep_out(args, cfg)
    _check_file_output(out, (".csv",), "--out")
    part = _partial_path(out)
    _check_collisions([("--out", out, False), ("--out", _config_path(out), False),
                       ("--out (partial)", part, False),
                       ("--out (partial)", _config_path(part), False)])
    if args.scheduler:
        _require_distributed()

    sweep_cfg = cfg.merged(sweep=tuple(args.param), sweep_out=out.name)
    header = (_config_header(args.argv, cfg.sequence, "sweep")
              + f"\nThe sweep's base configuration; rows of {out.name} add the swept values.")
    journal = _RowJournal(part, sweep_cfg.to_toml(
        header + f"\nPartial: the rows of the runs finished so far (of {len(runs)})."))
    bar = Progress(len(runs), f"sweep [{cfg.sequence}]", _progress_enabled(args), unit="run")
    done, counts = {}, {"ok": 0, "warning": 0, "failed": 0}
    interrupted = False
    cluster = _Cluster(args.scheduler)
    try:
        with cluster as client:
            bar.update(0)
            t0 = time.perf_counter()
            # a diverged run keeps its place as a failed row; the others finish
            for _, rows in iter_chunk_rows(chunks(runs, args.batch_size), client=client):
                for row in rows:
                    n = row["run"]
                    who = f"run {n} " + run_name(cfg, runs[n][0])
                    if row["status"] == "failed":
                        _warn("sweep", f"{who} failed: {row['error']}", bar)
                    elif row["warning"]:
                        _warn("sweep", f"{who}: {row['warning']}", bar)
                    counts[row["status"]] += 1
                    done[n] = row
                had_error = journal.error is not None
                journal.add(rows)
                if journal.error is not None and not had_error:
                    _warn("sweep", f"{_os_text(journal.error)}; the sweep goes on, keeping its "
                          "rows in memory", bar)
                bar.update(len(done))
            wall = time.perf_counter() - t0
    except KeyboardInterrupt:
        interrupted = True
    bar.clear()

    rows = [done.get(n) or not_run_row(n, values, kw) for n, (values, kw) in enumerate(runs)]
    if interrupted:
        word = _stop_word()
        if not done:
            print(f"tongue-ti sweep: {word} before the first run finished; no result written",
                  file=sys.stderr)
            return _stop_code()
        try:
            _write_sweep(part, rows, sweep_cfg,
                         header + f"\nPartial: {word} after {len(done)} of {len(runs)} runs.")
        except OSError as exc:
            print(f"tongue-ti sweep: {word} after {len(done)} of {len(runs)} runs; "
                  f"{_os_text(exc)}; {journal.where()}; {out} is untouched", file=sys.stderr)
            return _stop_code()
        print(f"tongue-ti sweep: {word} after {len(done)} of {len(runs)} runs; wrote the "
              f"finished rows to {part} (the others marked 'not run') and {_config_path(part)}; "
              f"{out} is untouched", file=sys.stderr)
        return _stop_code()
    try:
        _write_sweep(out, rows, sweep_cfg, header)
    except OSError as exc:  # e.g. the disk filled up: the rows written so far are kept
        print(f"tongue-ti sweep: error: {_os_text(exc)}; {journal.where()}", file=sys.stderr)
        return 2
    journal.remove()
    if not args.quiet:
        print(f"{len(rows)} runs ({counts['ok']} ok, {counts['warning']} with warnings, "
              f"{counts['failed']} failed) in {wall:.1f} s{cluster.where()}; wrote {out} and "
              f"{_config_path(out)}")
    bad = counts["warning"] + counts["failed"]
    if args.fail_on_warning and bad:
        raise RunFailed(f"{bad} of {len(rows)} runs failed or gave warnings (--fail-on-warning); "
                        f"their rows in {out} say why")
    return 0


# ============================================================================================
# report
# ============================================================================================
def cmd_report(args) -> int:
    from . import report

    if args.list:
        return report.main(["--list"])
    report.select_reports(report.REPORTS, args.only)  # a bad --only fails here, before running
    _check_dir_output(args.out, "--out")
    try:
        import nbformat  # noqa: F401
        import papermill  # noqa: F401
    except ImportError:
        raise MissingDependency("the reports need the notebook tools: "
                                "pip install 'tongue_ti[notebooks]'") from None
    chosen = report.select_reports(report.REPORTS, args.only)
    bar = Progress(len(chosen), "reports", _progress_enabled(args), unit="report")
    count = {"done": 0}

    def on_start(spec):
        bar.update(count["done"], spec.name)

    def on_result(r):
        count["done"] += 1
        if not args.quiet:
            bar.write(f"{r.name:<16} {r.status:<6} {r.seconds:7.1f} s"
                      + (f"  {r.error}" if r.error else ""))
        bar.update(count["done"])

    summary = report.build_reports(args.out, args.only, args.quick, progress=False,
                                   on_start=on_start, on_result=on_result)
    bar.clear()
    n = len(summary.results)
    if not args.quiet:
        print(f"{n - summary.failures}/{n} reports ok in {summary.seconds:.1f} s "
              f"({'quick' if summary.quick else 'full'}); index: {summary.index}")
    return 1 if summary.failures else 0


# ============================================================================================
# targets
# ============================================================================================
def cmd_targets(args) -> int:
    import numpy as np

    from .control import TARGET_NAMES, resolve_targets, target_document
    from .model import TongueModel
    from .muscles import MUSCLES

    cfg = build_config(args)
    model = (cfg.model() or TongueModel.default()).with_params(**cfg.params)
    rest = model.muscles.rest_lambda_mm()
    table = resolve_targets(cfg.simulate_kwargs().get("targets"), rest)
    full_doc = target_document(cfg.targets_file)
    doc = full_doc.get("targets", {})
    names = [n for n in TARGET_NAMES if n in table]
    if cfg.speaker:
        print(f"speaker {cfg.speaker}; targets "
              + (f"from {cfg.targets_file}" if cfg.targets_file else
                 "carried over from the shipped ones as fractions of rest λ (a first guess: "
                 "python -m tongue_ti.calibration --speaker FILE calibrates them)"))
    print("λ (mm) per muscle; * = below the rest λ (recruited)")
    print(f"{'target':<9}" + "".join(f"{m:>9}" for m in MUSCLES) + "   description")
    print(f"{'rest':<9}" + "".join(f"{v:9.2f}" for v in rest))
    for n in names:
        cells = "".join(f"{v:8.2f}{'*' if v < rest[k] - 1e-9 else ' '}"
                        for k, v in enumerate(table[n]))
        source = " (from --config/--target)" if n in cfg.targets else ""
        print(f"{n:<9}{cells}  {doc.get(n, {}).get('description', '')}{source}")
    criteria = full_doc.get("criteria", {})
    if criteria and not cfg.targets:
        print("\ncalibration criteria (" + str(cfg.targets_file) + ")")
        for n in names:
            failed = [r["criterion"] for r in criteria.get(n, []) if not r["holds"]]
            print(f"{n:<9}" + ("all hold" if not failed else "FAIL: " + "; ".join(failed)))
    if args.no_equilibrium:
        return 0

    from .simulate import EQUILIBRIUM_TOL_MM_S, equilibria

    status = Progress(None, "settling the targets", _progress_enabled(args))
    status.update(0)
    try:
        eqs = equilibria([table[n] for n in names], palate=cfg.palate, model=model, names=names,
                         raise_on_failure=False)
    finally:
        status.clear()
    mesh = model.mesh
    dors = np.asarray(mesh.dorsal_nodes)
    print(f"\nequilibria ({'with' if cfg.palate else 'without'} palate, settled to "
          f"{EQUILIBRIUM_TOL_MM_S:g} mm/s); positions x, y in mm (x grows backwards)")
    print(f"{'target':<9}{'dorsum top':>14}" + "".join(f"{f'node {j + 1}':>14}" for j in range(4))
          + f"{'max pen mm':>12}{'GGp N':>7}{'STY N':>7}{'HG N':>7}")
    for n, eq in zip(names, eqs):
        if isinstance(eq, Exception):
            print(f"{n:<9} failed: {' '.join(str(eq).split())}")
            continue
        top = dors[int(np.argmax(eq.nodes_mm[dors, 1]))]
        cells = [eq.nodes_mm[top]] + [eq.nodes_mm[i] for i in model.tracked_nodes]
        f = dict(zip(MUSCLES, eq.muscle_force_n))
        print(f"{n:<9}" + "".join(f"{x:7.1f},{y:6.1f}" for x, y in cells)
              + f"{float(eq.penetration_mm.max()):12.3f}{f['GGp']:7.2f}{f['STY']:7.2f}{f['HG']:7.2f}")
    return 0


# ============================================================================================
# the parser
# ============================================================================================
def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    ap = _Parser(prog="tongue-ti", description="2D finite-element tongue model (Perrier et al.): "
                 "simulate V1-[k]-V2 sequences, sweep parameters, render the reports.")
    ap.add_argument("--version", action="version", version=f"tongue_ti {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("simulate", help="simulate one sequence and print its measures",
                       description="Simulate one V1-[k]-V2 sequence from the settled V1 posture; "
                       "print closure, slides, loop orientation, peak forces and penetration.")
    _add_model_options(p)
    p.add_argument("--out", metavar="RESULT.npz", help="save the whole result (exact arrays)")
    p.add_argument("--csv", metavar="DIR", help="write DIR/<seq>.csv (time series: tracked nodes, "
                   "muscle forces and λ, contact) and DIR/<seq>_ema.csv (virtual EMA sensors T1–T4)")
    p.add_argument("--ema-rate", type=_finite_float, metavar="HZ",
                   help="resample the EMA file to HZ (default: the 1000 Hz record rate)")
    p.add_argument("--vtk", metavar="DIR|FILE.xdmf", help="ParaView export: DIR/<seq>.pvd + .vtu "
                   "frames, or one .xdmf file (needs meshio: pip install 'tongue_ti[export]')")
    p.add_argument("--vtk-every", type=_positive_int, default=1, metavar="N",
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
    _add_model_options(p)
    p.add_argument("--param", action="append", default=[], metavar="NAME=START:STOP:COUNT",
                   help="a swept quantity (repeatable; see above), e.g. k_back.GGp=-4:4:9")
    p.add_argument("--out", metavar="SWEEP.csv", help="output CSV (default <seq>_sweep.csv)")
    p.add_argument("--batch-size", type=_positive_int, default=8, metavar="N",
                   help="simulations per batched launch (default 8; larger on a GPU); on a "
                        "Dask cluster, one task each")
    p.add_argument("--scheduler", type=_scheduler_option, metavar="tcp://HOST:PORT|local:N",
                   help="run the batches on a Dask cluster: " + SCHEDULER_HELP + "; needs pip "
                        "install 'tongue_ti[distributed]'")
    p.add_argument("--fail-on-warning", action="store_true",
                   help="exit with code 3 when a run failed or gave a warning (a folded element, "
                        "unconverged Newton steps); the CSV is written all the same")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("report", help="execute the report notebooks (what 'make report' runs)",
                       description="Execute the report notebooks into HTML pages "
                       "(tongue_ti.report).")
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
    _add_model_options(p, sequence=False)
    p.add_argument("--no-equilibrium", action="store_true",
                   help="only the λ table (no simulation)")
    p.set_defaults(func=cmd_targets)
    return ap


def _message(exc) -> str:
    text = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
    return " ".join(str(text).split())


def main(argv=None) -> int:
    import threading

    argv = list(sys.argv[1:] if argv is None else argv)
    _SIGNAL["number"] = None
    if threading.current_thread() is not threading.main_thread():
        return _main(argv)
    # a signal the parent made us ignore (nohup, a shell's background job) stays ignored
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)
           if signal.getsignal(s) is not signal.SIG_IGN}
    try:
        return _main(argv)
    except KeyboardInterrupt:  # a signal before the command started (or after it ended)
        print(f"tongue-ti: {_stop_word()}; no result written", file=sys.stderr)
        return _stop_code()
    finally:
        for s, handler in old.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)


def _main(argv) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        return 2
    args.argv = argv
    debug = bool(os.environ.get("TONGUE_TI_DEBUG"))

    def one_line(message, category, filename, lineno, file=None, line=None):
        # a damaged cache entry: one line that names it, not the warning's source line
        if issubclass(category, CacheWarning):
            print(f"tongue-ti {args.command}: warning: {_message(message)}", file=sys.stderr)
        else:
            shown(message, category, filename, lineno, file, line)

    try:
        with warnings.catch_warnings():
            shown = warnings.showwarning
            if not debug:
                warnings.showwarning = one_line
            return args.func(args)
    except (RunFailed, SimulationDiverged) as exc:
        if debug:
            raise
        text = exc.reason if isinstance(exc, SimulationDiverged) else str(exc)
        print(f"tongue-ti {args.command}: error: {_message(text)}", file=sys.stderr)
        return 3
    except USER_ERRORS as exc:
        if debug:
            raise
        print(f"tongue-ti {args.command}: error: {_message(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output that cannot be written: read-only, full disk, …
        if debug:
            raise
        print(f"tongue-ti {args.command}: error: {_os_text(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        if debug:
            raise
        print(f"tongue-ti {args.command}: error: out of memory; shorten the run or use a smaller "
              "--batch-size", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"tongue-ti {args.command}: {_stop_word()}; no result written", file=sys.stderr)
        return _stop_code()


if __name__ == "__main__":
    sys.exit(main())
