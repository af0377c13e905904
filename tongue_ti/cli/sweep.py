"""``tongue-ti sweep``: a grid of runs in batches (here or on a Dask cluster), one CSV row per
run.  Finished rows are kept on disk as they come (``NAME.partial.csv``), so a full disk, a
kill or an interrupt keeps them."""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from ..engine.config import ConfigError, sweep_runs
from ..engine.export import MissingDependency, OutputStage, signals_deferred
from .display import Progress, progress_enabled, print_warning, run_name
from .exits import RunFailed, error_text, os_text, stop_code, stop_word
from .options import build_config
from .outputs import check_collisions, check_file_output, config_header, config_path, partial_path


def sweep_out(args, cfg) -> Path:
    """--out, else the [sweep] out of the --config file (a rerun from a sweep's own config
    writes to the same file), else <seq>_sweep.csv."""
    if args.out:
        return Path(args.out)
    if cfg.sweep_out and args.config:
        return Path(args.config).parent / cfg.sweep_out
    return Path(f"{cfg.sequence}_sweep.csv")


def write_sweep(out, rows, sweep_cfg, header):
    """The sweep CSV (run, swept values, status and quality, the summary measures, warning,
    error) and its configuration beside it, moved into place together."""
    from ..studies.sweep import write_rows

    with OutputStage() as stage:
        with open(stage.path(out), "w", newline="", encoding="utf-8") as fh:
            write_rows(fh, rows)
        stage.path(config_path(out)).write_text(sweep_cfg.to_toml(header), encoding="utf-8")


def require_distributed():
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise MissingDependency("--scheduler needs dask.distributed, which is not installed: "
                                "pip install 'tongue_ti[distributed]'") from None


class Cluster:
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
                                  f"{error_text(exc)}); start one with 'dask scheduler', or use "
                                  "--scheduler local:N") from None
        return self.client

    def __exit__(self, *exc):
        import logging

        # the sweep is written by now: on a loaded machine a local worker may take longer than
        # the nanny's few seconds to exit, and its "still alive ..., killing" is no news
        nanny = logging.getLogger("distributed.nanny")
        level = nanny.level
        nanny.setLevel(logging.ERROR)
        try:
            for thing in (self.client, self.cluster):
                if thing is not None:
                    thing.close()
        finally:
            nanny.setLevel(level)
        return False

    def where(self) -> str:
        if self.scheduler is None:
            return ""
        if self.cluster is not None:
            return f" on {self.scheduler[6:]} local Dask workers"
        return f" on the Dask cluster at {self.scheduler}"


class RowJournal:
    """A sweep's finished rows on disk as they come, in ``path`` (NAME.partial.csv) with its
    configuration beside it: a disk that fills up, or a kill, before the end keeps them.  A row
    that brings a new column rewrites the file (atomically); the others are appended.  A write
    that fails is undone (the file keeps whole rows) and recorded in ``error``; the sweep goes
    on."""

    def __init__(self, path, config_text):
        self.path, self.config_text = path, config_text
        self.rows, self.columns, self.kept, self.error = [], None, 0, None

    def add(self, rows):
        from ..studies.sweep import table_columns, write_rows

        self.rows += rows
        columns = table_columns(self.rows)
        try:
            if columns != self.columns or self.kept == 0 or not self.path.is_file():
                with OutputStage() as stage:
                    with open(stage.path(self.path), "w", newline="", encoding="utf-8") as fh:
                        write_rows(fh, self.rows, columns)
                    stage.path(config_path(self.path)).write_text(self.config_text,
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
            for p in (self.path, config_path(self.path)):
                try:
                    p.unlink(missing_ok=True)
                except OSError:
                    pass

    def where(self) -> str:
        """Where the finished rows are, for a message."""
        if self.kept:
            rows = "row is" if self.kept == 1 else "rows are"
            return (f"the {self.kept} finished {rows} in {self.path} (with "
                    f"{config_path(self.path)})")
        return "no finished row could be kept"


def cmd_sweep(args) -> int:
    from ..studies.sweep import chunks, iter_chunk_rows, not_run_row

    cfg = build_config(args)
    if cfg.sequence is None:
        raise ConfigError("no sequence given: e.g. 'tongue-ti sweep aka --param k_back.GGp=-4:4:9'")
    runs = sweep_runs(cfg, list(cfg.sweep) + list(args.param))  # checks every point first
    out = sweep_out(args, cfg)
    check_file_output(out, (".csv",), "--out")
    part = partial_path(out)
    check_collisions([("--out", out, False), ("--out", config_path(out), False),
                       ("--out (partial)", part, False),
                       ("--out (partial)", config_path(part), False)])
    if args.scheduler:
        require_distributed()

    sweep_cfg = cfg.merged(sweep=tuple(args.param), sweep_out=out.name)
    header = (config_header(args.argv, cfg.sequence, "sweep")
              + f"\nThe sweep's base configuration; rows of {out.name} add the swept values.")
    journal = RowJournal(part, sweep_cfg.to_toml(
        header + f"\nPartial: the rows of the runs finished so far (of {len(runs)})."))
    bar = Progress(len(runs), f"sweep [{cfg.sequence}]", progress_enabled(args), unit="run")
    done, counts = {}, {"ok": 0, "warning": 0, "failed": 0}
    interrupted = False
    cluster = Cluster(args.scheduler)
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
                        print_warning("sweep", f"{who} failed: {row['error']}", bar)
                    elif row["warning"]:
                        print_warning("sweep", f"{who}: {row['warning']}", bar)
                    counts[row["status"]] += 1
                    done[n] = row
                had_error = journal.error is not None
                journal.add(rows)
                if journal.error is not None and not had_error:
                    print_warning("sweep", f"{os_text(journal.error)}; the sweep goes on, keeping its "
                          "rows in memory", bar)
                bar.update(len(done))
            wall = time.perf_counter() - t0
    except KeyboardInterrupt:
        interrupted = True
    bar.clear()

    rows = [done.get(n) or not_run_row(n, values, kw) for n, (values, kw) in enumerate(runs)]
    if interrupted:
        word = stop_word()
        if not done:
            print(f"tongue-ti sweep: {word} before the first run finished; no result written",
                  file=sys.stderr)
            return stop_code()
        try:
            write_sweep(part, rows, sweep_cfg,
                         header + f"\nPartial: {word} after {len(done)} of {len(runs)} runs.")
        except OSError as exc:
            print(f"tongue-ti sweep: {word} after {len(done)} of {len(runs)} runs; "
                  f"{os_text(exc)}; {journal.where()}; {out} is untouched", file=sys.stderr)
            return stop_code()
        print(f"tongue-ti sweep: {word} after {len(done)} of {len(runs)} runs; wrote the "
              f"finished rows to {part} (the others marked 'not run') and {config_path(part)}; "
              f"{out} is untouched", file=sys.stderr)
        return stop_code()
    try:
        write_sweep(out, rows, sweep_cfg, header)
    except OSError as exc:  # e.g. the disk filled up: the rows written so far are kept
        print(f"tongue-ti sweep: error: {os_text(exc)}; {journal.where()}", file=sys.stderr)
        return 2
    journal.remove()
    if not args.quiet:
        print(f"{len(rows)} runs ({counts['ok']} ok, {counts['warning']} with warnings, "
              f"{counts['failed']} failed) in {wall:.1f} s{cluster.where()}; wrote {out} and "
              f"{config_path(out)}")
    bad = counts["warning"] + counts["failed"]
    if args.fail_on_warning and bad:
        raise RunFailed(f"{bad} of {len(rows)} runs failed or gave warnings (--fail-on-warning); "
                        f"their rows in {out} say why")
    return 0
