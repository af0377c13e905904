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

import os
import signal
import sys
import warnings

from ..errors import CacheWarning
from ..engine.simulate import SimulationDiverged
# the command's parts, re-exported so that tongue_ti.cli.<name> keeps working
from .display import (Progress, format_value, format_number, progress_enabled, print_warning,  # noqa: F401
                      format_summary, run_name)
from .exits import (USER_ERRORS, RunFailed, error_text, on_signal, os_text,  # noqa: F401
                    SIGNAL_STATE, stop_code, stop_note, stop_word)
from .options import (parse_pairs, set_option, target_options,  # noqa: F401
                      timing_option, build_config)
from .outputs import (ANIMATION_SUFFIXES, EMA_ROW_BYTES, MAX_OUTPUT_BYTES,  # noqa: F401
                      PLOT_SUFFIXES, check_collisions, check_dir_output, check_file_output,
                      check_folder, config_header, config_path, effective_config,
                      partial_path)
from .parser import (SCHEDULER_HELP, add_model_options, finite_float, Parser,  # noqa: F401
                     positive_int, scheduler_option, build_parser)
from .report import cmd_report  # noqa: F401
from .simulate import (check_ema_size, check_simulate_collisions,  # noqa: F401
                       write_simulate_outputs, cmd_simulate)
from .sweep import (Cluster, require_distributed, RowJournal, sweep_out,  # noqa: F401
                    write_sweep, cmd_sweep)
from .targets import cmd_targets  # noqa: F401


def main(argv=None) -> int:
    import threading

    argv = list(sys.argv[1:] if argv is None else argv)
    SIGNAL_STATE["number"] = None
    if threading.current_thread() is not threading.main_thread():
        return _main(argv)
    # a signal the parent made us ignore (nohup, a shell's background job) stays ignored
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)
           if signal.getsignal(s) is not signal.SIG_IGN}
    try:
        return _main(argv)
    except KeyboardInterrupt:  # a signal before the command started (or after it ended)
        print(f"tongue-ti: {stop_word()}; no result written", file=sys.stderr)
        return stop_code()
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
            print(f"tongue-ti {args.command}: warning: {error_text(message)}", file=sys.stderr)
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
        print(f"tongue-ti {args.command}: error: {error_text(text)}", file=sys.stderr)
        return 3
    except USER_ERRORS as exc:
        if debug:
            raise
        print(f"tongue-ti {args.command}: error: {error_text(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output that cannot be written: read-only, full disk, …
        if debug:
            raise
        print(f"tongue-ti {args.command}: error: {os_text(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        if debug:
            raise
        print(f"tongue-ti {args.command}: error: out of memory; shorten the run or use a smaller "
              "--batch-size", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"tongue-ti {args.command}: {stop_word()}; no result written", file=sys.stderr)
        return stop_code()
