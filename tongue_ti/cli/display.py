"""What a command shows: the progress bar on a terminal, the summary of a run, a run's name as
the user gave it, and warnings on stderr."""
from __future__ import annotations

import math
import sys
from pathlib import Path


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


def progress_enabled(args) -> bool:
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


def format_value(x, spec="+.2f", unit=""):
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) \
        else f"{x:{spec}}{unit}"


def format_summary(result, wall_s=None) -> str:
    from ..model.muscles import MUSCLES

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
    # the slide (+ forward) as every page names it, then its x (+ backward) and y (+ up) parts
    lines.append(f"{'during closure':<26}{'slide (+ fwd)':>15}{'dx (+ back)':>14}{'dy (+ up)':>12}   loop")
    for j, node in enumerate(result.tracked_nodes):
        k = j + 1
        lines.append(f"{f'  node {k} (mesh node {int(node):3d})':<26}"
                     f"{format_value(row[f'node{k}_forward_slide_mm']) + ' mm':>15}"
                     f"{format_value(row[f'node{k}_slide_x_mm']) + ' mm':>14}"
                     f"{format_value(row[f'node{k}_slide_y_mm']) + ' mm':>12}   {row[f'node{k}_loop']}")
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


def format_number(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def run_name(cfg, values=None) -> str:
    """The run as a user named it: ``[aka]`` and what differs from the defaults, e.g.
    ``[aka] (no palate, trans=0 ms, k_back.STY=70 mm)``, or the swept ``values`` of a sweep run."""
    from dataclasses import asdict

    from ..model.control import Timing

    if values is not None:
        parts = [f"{c}={format_number(v)}" for c, v in values.items()]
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
                         f"{k}={','.join(map(format_number, v)) if isinstance(v, tuple) else format_number(v)}")
    return f"[{cfg.sequence}]" + (f" ({', '.join(parts)})" if parts else "")


def print_warning(command, text, bar=None):
    line = f"tongue-ti {command}: warning: {text}"
    if bar is not None:
        bar.write(line, stream=sys.stderr)
    else:
        print(line, file=sys.stderr, flush=True)
