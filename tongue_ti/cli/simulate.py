"""``tongue-ti simulate``: one V1-[k]-V2 run, its measures printed, its results written
(``--out``, ``--csv``, ``--vtk``, ``--plot``, ``--animate``), each with its configuration beside
it; with ``--keep-partial`` the records before a failure or an interrupt."""
from __future__ import annotations

import sys
import time
import warnings

from ..engine.config import ConfigError, validate_simulate_kwargs
from ..errors import QualityWarning
from ..engine.export import OutputStage
from ..engine.simulate import SimulationDiverged, SimulationInterrupted
from .display import Progress, progress_enabled, print_warning, format_summary, run_name
from .exits import RunFailed, stop_code, stop_note
from .options import build_config
from .outputs import (ANIMATION_SUFFIXES, EMA_ROW_BYTES, MAX_OUTPUT_BYTES, PLOT_SUFFIXES,
                      check_collisions, check_dir_output, check_file_output, config_header,
                      config_path, effective_config, partial_path)


def check_ema_size(args, cfg):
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


def cmd_simulate(args) -> int:
    from ..engine.export import require_meshio
    from ..engine.simulate import simulate_batch

    cfg = build_config(args)
    kwargs = cfg.simulate_kwargs()
    validate_simulate_kwargs(kwargs)
    # outputs are checked before the run, so a bad path costs no simulation
    out = check_file_output(args.out, (".npz",), "--out") if args.out else None
    plot = check_file_output(args.plot, PLOT_SUFFIXES, "--plot") if args.plot else None
    anim = check_file_output(args.animate, ANIMATION_SUFFIXES, "--animate") if args.animate else None
    csv_dir = check_dir_output(args.csv, "--csv") if args.csv else None
    vtk = None
    if args.vtk:
        require_meshio()
        vtk = (check_file_output(args.vtk, (".xdmf",), "--vtk") if args.vtk.lower().endswith(".xdmf")
               else check_dir_output(args.vtk, "--vtk"))
    check_ema_size(args, cfg)
    if args.vtk_every < 1:
        raise ConfigError("--vtk-every must be >= 1")
    check_simulate_collisions(args, cfg, out, plot, anim, csv_dir, vtk)
    name = run_name(cfg)

    status = Progress(None, f"simulating [{cfg.sequence}]", progress_enabled(args))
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
        result.stats["failure"] = stop_note(str(result.stats.get("failure", "")))
        out, plot, anim = (partial_path(p) if p else None for p in (out, plot, anim))
        if vtk is not None and vtk.suffix.lower() == ".xdmf":
            vtk = partial_path(vtk)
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
        out, plot, anim = (partial_path(p) if p else None for p in (out, plot, anim))
        if vtk is not None and vtk.suffix.lower() == ".xdmf":
            vtk = partial_path(vtk)

    header = config_header(args.argv, result.sequence)
    if failure is not None:
        header += (f"\nPartial result: the run failed at t = {result.failed_at_ms:.2f} ms "
                   f"({failure.reason})")
    elif interrupted:
        header += f"\nPartial result: {result.stats['failure']}"
    config_text = effective_config(result).to_toml(header)
    made = [d for d in (csv_dir, vtk if vtk is not None and vtk.suffix.lower() != ".xdmf" else None)
            if d is not None and not d.exists()]
    try:
        written, n_vtu = write_simulate_outputs(args, result, config_text, out, csv_dir, vtk,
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
        return stop_code()
    if failure is not None:
        raise RunFailed(f"{name} failed: {failure.reason}; kept the {len(result.time_s)} records "
                        f"up to the failure in {files or 'no file (give --out or --csv)'}")
    if not args.quiet:
        print(format_summary(result, wall))
        if written:
            print("wrote " + files)
    if not result.ok:
        print_warning("simulate", f"{name}: " + "; ".join(result.quality_warnings())
              + "; treat the result with care")
    return 0


def check_simulate_collisions(args, cfg, out, plot, anim, csv_dir, vtk):
    """Every file simulate may write (the partial names too, with --keep-partial), checked for
    collisions before the run."""
    from ..model.control import parse_sequence

    seq = parse_sequence(cfg.sequence, cfg.k_target).text
    files, folders = [], []
    for tag in ("", ".partial") if args.keep_partial else ("",):
        def file(option, path, config=True):
            files.append((option, path, False))
            if config:
                files.append((option, config_path(path), True))

        part = (lambda p: partial_path(p)) if tag else (lambda p: p)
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
    check_collisions(files, folders)


def write_simulate_outputs(args, result, config_text, out, csv_dir, vtk, plot, anim):
    from ..engine.export import write_csv, write_ema_csv, write_vtk, write_xdmf

    tag = ".partial" if result.partial else ""
    with OutputStage() as stage:
        configs = []

        def beside(path):
            cpath = config_path(path)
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
            from ..reports.figures import figure_vcv_trajectories

            figure_vcv_trajectories(result).savefig(stage.path(plot), dpi=120)
            beside(plot)
        if anim:
            from ..reports.figures import animate_sequence

            animate_sequence(result, stage.path(anim))
            beside(anim)
        written = [p for p in stage.finals if p.suffix != ".vtu"]
        return written, len(stage.finals) - len(written)
