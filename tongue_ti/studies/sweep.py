"""Parameter sweeps: many runs in batched chunks, in this process or on a Dask cluster, into one
table with a row per run.

    rows = tongue_ti.studies.sweep("aka", ["k_back.GGp=-4:4:9"])                  # here, 8 runs a chunk
    rows = tongue_ti.studies.sweep(cfg, {"k_back.GGp": [-2, 0, 2], "E_max_pa": [8e4, 1e5]},
                           client=Client("tcp://host:8786"))              # on a Dask cluster
    rows = tongue_ti.studies.sweep("aka", [{"k_back.GGp": 2}, {"timing.trans": 20}])  # a list of variants

``base`` is a :class:`~tongue_ti.engine.config.Config`, a sequence (``"aka"``) or a dict in the
configuration file's layout (``{"sequence": "aka", "solver": {"dt_s": 1e-3}}``).  ``params`` is
a list of axes ``"NAME=START:STOP:COUNT"`` (the grammar of ``tongue-ti sweep --param``) or a
dict {NAME: values}, whose Cartesian product is run (the base's own ``[sweep]`` axes included),
or a list of dicts {NAME: value}, one run each.

The rows (dicts, in run order whatever the order the chunks finished in) are what the
``tongue-ti sweep`` CSV holds: ``run``, the swept values, ``status`` (ok / warning / failed),
the quality columns, the summary measures of :func:`tongue_ti.engine.export.summary_row`,
``warning`` and ``error``.  A run that diverged keeps its row, with status ``failed`` and the
cause in ``error``.  ``pandas.DataFrame(rows)`` makes a data frame; :func:`write_csv` a CSV.

On a cluster each chunk is one task; each worker process starts Taichi once (the package's
guarded :func:`tongue_ti.init`, CPU unless the worker's code chose otherwise) and runs one chunk
at a time.  A chunk whose worker dies is rerun by the scheduler on another worker (up to
Dask's ``distributed.scheduler.allowed-failures``, 3 by default); one that raises is retried
``retries`` times; a chunk that still fails keeps its rows, status ``failed`` and the cause in
``error``.
"""
from __future__ import annotations

import math
import threading
import uuid
import warnings

# Taichi is one runtime per process and its kernels are not to be launched from two threads at
# once: a Dask worker with several threads runs its chunks one after the other.
_TAICHI_LOCK = threading.Lock()

# where a table's columns go: run, swept values, these, the measures, then warning and error
FRONT_COLUMNS = ("status", "sequence", "palate", "dt_s", "ok", "folded", "worst_jacobian_ratio",
                 "unconverged_steps", "split_steps", "failed_at_ms")
DEFAULT_BATCH_SIZE = 8
DEFAULT_RETRIES = 2


def _base_config(base):
    from ..engine.config import Config, ConfigError

    if isinstance(base, Config):
        cfg = base
    elif isinstance(base, str):
        cfg = Config(sequence=base)
    elif isinstance(base, dict):
        cfg = Config.from_dict(base, source="the sweep's base")
    else:
        raise ConfigError(f"base={base!r}: give a Config, a sequence like 'aka' or a dict in the "
                          "configuration file's layout")
    if cfg.sequence is None:
        raise ConfigError("the sweep's base names no sequence: e.g. tongue_ti.studies.sweep('aka', ...)")
    return cfg


def _value_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(float(value))  # exact: the axis parser reads it back to the same float
    return str(value)


def _axis(name, values) -> str:
    if isinstance(values, (str, bool, int, float)):
        values = [values]
    return f"{name}=" + ",".join(_value_text(v) for v in values)


def expand(base, params=()) -> list:
    """The runs of a sweep: [(swept values {column: value}, simulate() keyword arguments)], each
    checked (λ ranges, time step, …) before anything runs; see the module's docstring."""
    from ..engine.config import MAX_SWEEP_RUNS, ConfigError, sweep_runs

    cfg = _base_config(base)
    if isinstance(params, str):  # list("k_back.GGp=-1:1:3") would be its characters
        raise ConfigError(f"params={params!r} is a string; give a list of axes, e.g. "
                          f"[{params!r}], a dict {{NAME: values}} or a list of dicts")
    if isinstance(params, dict):
        # the run count from the axes' sizes, before a billion values are turned into text
        sizes = [1 if isinstance(v, (str, bool, int, float)) else len(v)
                 for v in params.values() if isinstance(v, (str, bool, int, float)) or
                 hasattr(v, "__len__")]
        if math.prod(sizes) > MAX_SWEEP_RUNS:
            raise ConfigError(f"the sweep has {math.prod(sizes)} runs, more than "
                              f"{MAX_SWEEP_RUNS}; use fewer points")
        return sweep_runs(cfg, list(cfg.sweep) + [_axis(k, v) for k, v in params.items()])
    params = list(params)
    if params and all(isinstance(p, dict) for p in params):  # a list of variants
        if cfg.sweep:
            raise ConfigError(f"the base has sweep axes {list(cfg.sweep)}; give either axes or a "
                              "list of variants")
        if len(params) > MAX_SWEEP_RUNS:
            raise ConfigError(f"the sweep has {len(params)} runs, more than {MAX_SWEEP_RUNS}")
        return [sweep_runs(cfg, [_axis(k, v) for k, v in variant.items()])[0]
                for variant in params]
    if any(isinstance(p, dict) for p in params):
        raise ConfigError("params mixes variants (dicts) and axes; give one kind")
    return sweep_runs(cfg, list(cfg.sweep) + params)


def chunks(runs, batch_size=DEFAULT_BATCH_SIZE) -> list:
    """``runs`` cut into chunks of ``batch_size`` [(run number, values, kwargs)], one batched
    launch (and, on a cluster, one task) each."""
    if not isinstance(batch_size, int) or isinstance(batch_size, bool) or batch_size < 1:
        raise ValueError(f"batch_size={batch_size!r} must be a whole number >= 1")
    numbered = [(n, values, kw) for n, (values, kw) in enumerate(runs)]
    return [numbered[i: i + batch_size] for i in range(0, len(numbered), batch_size)]


def result_row(n, values, kw, res) -> dict:
    """The table row of run ``n``: its swept ``values`` and the result ``res`` of simulating
    ``kw`` (a SimulationResult or the SimulationDiverged that stopped it)."""
    from ..engine.export import summary_row
    from ..model.params import ModelParams
    from ..engine.simulate import SimulationDiverged

    row = {"run": n, **values}
    if isinstance(res, SimulationDiverged):
        quality = res.partial.quality() if res.partial is not None else {}
        row.update(status="failed", sequence=kw["sequence"], palate=kw["palate"],
                   dt_s=kw.get("dt_s", ModelParams().dt_s), **quality)
        row.update(ok=False, warning="", error=" ".join(res.reason.split()))
        return row
    notes = res.quality_warnings()
    row.update(status="ok" if res.ok else "warning", warning="; ".join(notes), error="")
    for c, v in summary_row(res).items():  # a swept max_penetration_mm keeps its column
        row[f"{c}_measured" if c in values and c != "dt_s" else c] = v
    return row


def _lost_row(n, values, kw, status, error) -> dict:
    from ..model.params import ModelParams

    return {"run": n, **values, "status": status, "sequence": kw["sequence"],
            "palate": kw["palate"], "dt_s": kw.get("dt_s", ModelParams().dt_s), "warning": "",
            "error": error}


def not_run_row(n, values, kw, why="interrupted before this run") -> dict:
    """The row of a run that never ran (status ``not run``)."""
    return _lost_row(n, values, kw, "not run", why)


def run_chunk(chunk) -> list:
    """Simulate one chunk [(run number, values, kwargs)] in one batched launch; its rows.

    What a Dask worker runs: Taichi starts on the first chunk of the process (the guarded
    :func:`tongue_ti.init`; a later chunk finds it running) and chunks take turns."""
    from ..errors import QualityWarning
    from ..runtime import ensure_init
    from ..engine.simulate import simulate_batch

    with _TAICHI_LOCK:
        ensure_init()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", QualityWarning)  # the rows say it, naming the run
            results = simulate_batch([kw for _, _, kw in chunk], on_failure="return")
    return [result_row(n, values, kw, res) for (n, values, kw), res in zip(chunk, results)]


def _on_cluster(client, parts, retries):
    from distributed import as_completed

    tag = uuid.uuid4().hex[:8]
    futures = {client.submit(run_chunk, part, key=f"tongue-ti-sweep-{tag}-{i}", pure=False,
                             retries=retries): i for i, part in enumerate(parts)}
    try:
        for future in as_completed(futures):
            i = futures[future]
            try:
                rows = future.result()
            except Exception as exc:  # e.g. KilledWorker: its worker died too often
                why = f"the chunk failed on the Dask cluster: {type(exc).__name__}: {exc}"
                rows = [_lost_row(n, values, kw, "failed", " ".join(why.split()))
                        for n, values, kw in parts[i]]
            future.release()
            yield i, rows
    finally:  # interrupted: the chunks not yet finished stop
        client.cancel([f for f in futures if not f.done()])


def iter_chunk_rows(parts, *, client=None, retries=DEFAULT_RETRIES):
    """(chunk index, its rows) for each of the chunks ``parts`` (see :func:`chunks`), as they
    finish: in order here when ``client`` is None, in any order on the cluster of the
    dask.distributed ``client``."""
    if client is None:
        for i, part in enumerate(parts):
            yield i, run_chunk(part)
    else:
        yield from _on_cluster(client, parts, retries)


def sweep(base, params=(), *, client=None, batch_size=DEFAULT_BATCH_SIZE,
          retries=DEFAULT_RETRIES) -> list:
    """Run a sweep (see the module's docstring) in chunks of ``batch_size`` runs through
    :func:`tongue_ti.simulate_batch`: here when ``client`` is None, else on the Dask cluster of
    the dask.distributed ``client``.  Returns the rows, one dict per run, in run order."""
    parts = chunks(expand(base, params), batch_size)
    done = [None] * len(parts)
    for i, rows in iter_chunk_rows(parts, client=client, retries=retries):
        done[i] = rows
    return [row for rows in done for row in rows]


def table_columns(rows) -> list:
    """The columns of ``rows`` in the CSV's order: run, the swept values, status and quality,
    the measures, warning and error."""
    values, seen = [], []
    for row in rows:
        keys = list(row)
        end = keys.index("status") if "status" in keys else len(keys)
        values += [c for c in keys[1:end] if c not in values]
        seen += [c for c in keys if c not in seen]
    head = ["run", *values, *[c for c in FRONT_COLUMNS if c in seen]]
    return head + [c for c in seen if c not in head and c not in ("warning", "error")] \
        + ["warning", "error"]


def write_rows(fh, rows, columns=None, header=True) -> None:
    """``rows`` as CSV to the text file ``fh`` (floats exactly, as ``repr`` writes them), in
    ``columns`` (default :func:`table_columns`), with the header line unless ``header`` False
    (rows appended to a file that has it)."""
    import csv

    w = csv.DictWriter(fh, fieldnames=columns or table_columns(rows), restval="")
    if header:
        w.writeheader()
    for row in rows:
        w.writerow({c: (repr(float(v)) if isinstance(v, float) else v) for c, v in row.items()})


def write_csv(rows, path) -> None:
    """``rows`` as a CSV file (what ``tongue-ti sweep`` writes, without its configuration)."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        write_rows(fh, rows)
