"""Exports of a :class:`tongue_ti.engine.results.SimulationResult` for other tools.

* ``.npz`` — :meth:`SimulationResult.save` / ``load`` (exact round trip);
* :func:`write_csv` — one row per record: time, tracked nodes, muscle forces and λ, contact;
* :func:`write_ema_csv` — the four tracked nodes as virtual EMA sensors T1–T4 (front to back),
  sample rate in the header, optionally resampled, so simulated and measured sensor tracks
  compare directly (:func:`read_ema_csv` reads it back);
* :func:`write_vtk` (``.pvd`` + one ``.vtu`` per frame, moving mesh) and :func:`write_xdmf`
  (one file, fixed first-frame geometry + ``displacement_mm``) for ParaView, through meshio
  (``pip install tongue_ti[export]``).

Every writer writes under a temporary name in the target folder and moves the file into place
when it is complete (:class:`OutputStage`), so an interrupted export leaves no half file.
Frame and units as everywhere in the package: mm, s, N; x grows towards the back of the head.
"""
from __future__ import annotations

import csv
import errno
import os
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.muscles import MUSCLES

EMA_SENSORS = ("T1", "T2", "T3", "T4")  # tracked nodes 1-4, front to back
MESHIO_HINT = "pip install 'tongue_ti[export]'"


class MissingDependency(ImportError):
    """An optional dependency an export needs is not installed (the message says how to get it)."""


# --------------------------------------------------------------------------------------------
# all-or-nothing writing
# --------------------------------------------------------------------------------------------
class OutputStage:
    """Files written under temporary names beside their final paths and moved into place together
    by :meth:`commit`; :meth:`discard` (or an exception inside ``with``) removes them.

    The temporary names keep the final suffix, since numpy, matplotlib and meshio pick the format
    from it.  :meth:`commit` is all or nothing: when one move fails (a directory in the way, a
    vanished folder) the files already moved are taken back, the files they replaced restored
    and the temporary files removed; Ctrl-C and SIGTERM wait until it is done."""

    def __init__(self):
        self._moves: list[tuple[Path, Path]] = []

    def path(self, final) -> Path:
        """Stage one output.

        Parameters
        ----------
        final : str or pathlib.Path
            Where the file belongs.

        Returns
        -------
        pathlib.Path
            The temporary file to write instead (beside ``final``, with its suffix).
        """
        final = Path(final)
        with signals_deferred():  # no temporary file that nobody would remove
            fd, tmp = tempfile.mkstemp(dir=final.parent, prefix=f".{final.stem}.",
                                       suffix=".tmp" + final.suffix)
            os.close(fd)
            self._moves.append((Path(tmp), final))
        return Path(tmp)

    @property
    def finals(self) -> list[Path]:
        """The final paths staged so far."""
        return [final for _, final in self._moves]

    def commit(self) -> list[Path]:
        """Move every staged file into place, all or nothing.

        Returns
        -------
        list of pathlib.Path
            The final paths.

        Raises
        ------
        OSError
            When a move fails (a directory in the way, a vanished folder), naming the final
            path; then nothing is left changed.
        """
        mode = 0o666 & ~_umask()  # mkstemp makes 0600 files; give the usual permissions
        moved, backups = [], []  # finals in place; (backup, final) of the files they replace
        with signals_deferred():
            try:
                for tmp, final in self._moves:
                    os.chmod(tmp, mode)
                    if final.is_dir() and not final.is_symlink():
                        raise IsADirectoryError(errno.EISDIR, "a directory is in the way",
                                                str(final))
                    backup = final.with_name(f".{final.name}.{os.getpid()}.{len(backups)}.bak")
                    try:
                        os.replace(final, backup)
                        backups.append((backup, final))
                    except FileNotFoundError:
                        pass  # nothing to replace
                    try:
                        os.replace(tmp, final)
                    except OSError as exc:  # name the output, not the temporary file
                        raise OSError(exc.errno, exc.strerror, str(final)) from None
                    moved.append(final)
            except BaseException:
                for final in moved:
                    final.unlink(missing_ok=True)
                for backup, final in backups:
                    os.replace(backup, final)
                self.discard()
                raise
            for backup, _ in backups:
                backup.unlink(missing_ok=True)
            self._moves = []
        return moved

    def discard(self):
        """Remove the staged temporary files; nothing is moved."""
        for tmp, _ in self._moves:
            tmp.unlink(missing_ok=True)
        self._moves = []

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.commit()
            return False
        final = self._final_of(exc) if isinstance(exc, OSError) else None
        self.discard()
        if final is not None:  # "cannot write '.x.ab12.tmp.csv'" would name no file of the user's
            raise OSError(exc.errno, exc.strerror, str(final)) from None
        return False

    def _final_of(self, exc):
        """The output an OSError while writing is about: the one of its temporary file, or the
        file being written (the last one staged) when the error names none, as a full disk's
        does; None when it names another file."""
        if not self._moves:
            return None
        if not exc.filename:
            return self._moves[-1][1]
        return next((final for tmp, final in self._moves if str(tmp) == str(exc.filename)), None)


@contextmanager
def signals_deferred():
    """Ctrl-C and SIGTERM wait until the block is done (in the main thread; elsewhere a no-op):
    for the few statements that must not be cut in half, such as moving outputs into place.
    (A signal mask would not do: another thread, e.g. Taichi's, can take the signal.)"""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    sigs = (signal.SIGINT, signal.SIGTERM)
    old = {s: signal.signal(s, lambda signum, frame: pending.append(signum)) for s in sigs}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        if pending:  # now the usual handler acts on it (KeyboardInterrupt, or the CLI's)
            signal.raise_signal(pending[0])


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _staged(path, stage):
    """(path to write, stage to commit here or None when the caller's stage commits)."""
    if stage is not None:
        return stage.path(path), None
    own = OutputStage()
    return own.path(path), own


def _finish(own, ok=True):
    if own is not None:
        own.commit() if ok else own.discard()


# --------------------------------------------------------------------------------------------
# summary measures (one flat row: simulate's summary and the sweep CSV share it)
# --------------------------------------------------------------------------------------------
def summary_row(result) -> dict:
    """A result's measures (docs/model.md, Measured outcomes) as one flat row.

    Parameters
    ----------
    result : SimulationResult
        The run.

    Returns
    -------
    dict
        {column: value}, units in the names: the quality fields, ``closure_onset_ms``,
        ``closure_release_ms``, ``closure_duration_ms``, per tracked node
        ``node<j>_slide_x_mm``, ``node<j>_slide_y_mm``, ``node<j>_forward_slide_mm``,
        ``node<j>_loop`` and ``node<j>_loop_area_mm2``, each muscle's
        ``<muscle>_peak_force_n``, ``max_penetration_mm`` and
        ``penetration_oscillation_mm``.  The sweep CSV's columns.
    """
    on, off = result.closure_s
    # rounding to a nanosecond drops float noise such as 204.00000000000003 (the closure ends
    # are interpolated between records, so they need not fall on whole records)
    row = {"sequence": result.sequence, "palate": result.palate, "dt_s": result.dt_s,
           **result.quality(),  # ok, folded, worst_jacobian_ratio, unconverged/split steps
           "closure_onset_ms": round(1e3 * on, 6), "closure_release_ms": round(1e3 * off, 6),
           "closure_duration_ms": round(1e3 * (off - on), 6)}
    slide = result.slide_mm()
    area = result.signed_loop_area_mm2()
    orient = result.loop_orientation()
    for j in range(len(result.tracked_nodes)):
        row[f"node{j + 1}_slide_x_mm"] = float(slide[j, 0])
        row[f"node{j + 1}_slide_y_mm"] = float(slide[j, 1])
        row[f"node{j + 1}_forward_slide_mm"] = float(-slide[j, 0])
        row[f"node{j + 1}_loop"] = orient[j]
        row[f"node{j + 1}_loop_area_mm2"] = float(area[j])
    for m, f in result.peak_muscle_force_n().items():
        row[f"{m}_peak_force_n"] = f
    row["max_penetration_mm"] = result.max_penetration_mm()
    row["penetration_oscillation_mm"] = result.penetration_oscillation_mm()
    return row


# --------------------------------------------------------------------------------------------
# time-series CSV
# --------------------------------------------------------------------------------------------
def timeseries_table(result):
    """A result's time series as a table.

    Parameters
    ----------
    result : SimulationResult
        The run.

    Returns
    -------
    names : list of str
        The columns: ``time_s``, ``node<j>_x_mm`` / ``node<j>_y_mm`` per tracked node,
        ``<muscle>_force_n`` and ``<muscle>_lambda_mm`` per muscle, ``contact_force_n`` (the
        sum of the nodal normal palate forces), ``max_penetration_mm`` (the deepest node) and
        ``in_contact`` (1 while a dorsal node penetrates the palate).
    table : numpy.ndarray
        (T, len(names)) values.
    """
    names = ["time_s"]
    cols = [result.time_s]
    path = result.tracked_path_mm()
    for j in range(path.shape[1]):
        names += [f"node{j + 1}_x_mm", f"node{j + 1}_y_mm"]
        cols += [path[:, j, 0], path[:, j, 1]]
    for k, m in enumerate(MUSCLES):
        names.append(f"{m}_force_n")
        cols.append(result.muscle_force_n[:, k])
    for k, m in enumerate(MUSCLES):
        names.append(f"{m}_lambda_mm")
        cols.append(result.lambda_mm[:, k])
    names += ["contact_force_n", "max_penetration_mm", "in_contact"]
    cols += [result.contact_force_n.sum(axis=1), result.penetration_mm.max(axis=1),
             result.in_contact.astype(float)]
    return names, np.column_stack(cols)


def _write_rows(path, names, table, comments=()):
    with open(path, "w", newline="", encoding="utf-8") as fh:
        for line in comments:
            fh.write(f"# {line}\n")
        w = csv.writer(fh)
        w.writerow(names)
        for row in table:
            w.writerow([repr(float(v)) for v in row])  # repr: exact float round trip


def _write_table(path, stage, names, table, comments=()) -> Path:
    """CSV rows written under a temporary name and moved into place (or left to ``stage``)."""
    tmp, own = _staged(path, stage)
    try:
        _write_rows(tmp, names, table, comments)
    except BaseException:
        _finish(own, ok=False)
        raise
    _finish(own)
    return Path(path)


def write_csv(result, path, *, stage=None) -> Path:
    """Write a result's time series as CSV, one row per record (:func:`timeseries_table`'s
    columns).

    Parameters
    ----------
    result : SimulationResult
        The run; a partial one says so in a ``#`` header line.
    path : str or pathlib.Path
        The file; it appears only when complete.
    stage : OutputStage, optional
        Leave the file to this stage to commit (default: moved into place here).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    names, table = timeseries_table(result)
    return _write_table(path, stage, names, table, _partial_note(result))


def _partial_note(result) -> list:
    """Header lines that mark the records before a failure (empty for a finished run)."""
    if not getattr(result, "partial", False):
        return []
    why = str(result.stats.get("failure", ""))
    if why.startswith(("interrupted", "terminated")):
        return [f"partial: {why}; these are the records before it"]
    return [f"partial: the run failed at t = {result.failed_at_ms:.2f} ms; these are the records "
            f"up to the failure ({result.stats.get('failure', '')})"]


def read_csv(path) -> dict:
    """Read a file written by :func:`write_csv` or :func:`write_ema_csv`.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (``#`` lines are skipped).

    Returns
    -------
    dict
        {column: (T,) array}.
    """
    with open(path, newline="", encoding="utf-8") as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    names, data = rows[0], np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
    return {n: data[:, k] for k, n in enumerate(names)}


# --------------------------------------------------------------------------------------------
# EMA-style virtual sensors
# --------------------------------------------------------------------------------------------
@dataclass
class EmaRecording:
    """Sensor tracks, simulated (:func:`ema_recording`) or read (:func:`read_ema_csv`).

    Attributes
    ----------
    time_s : numpy.ndarray
        (T,) sample times (s).
    positions_mm : numpy.ndarray
        (T, S, 2) each sensor's position (mm).
    sensors : tuple of str
        The S sensor names ("T1" … "T4", front to back).
    sample_rate_hz : float
        The sample rate (Hz).
    meta : dict
        The header's other ``key: value`` lines (sequence, sensors, units, frame …).
    """

    time_s: np.ndarray
    positions_mm: np.ndarray
    sensors: tuple
    sample_rate_hz: float
    meta: dict = field(default_factory=dict)

    def sensor_mm(self, name) -> np.ndarray:
        """One sensor's track.

        Parameters
        ----------
        name : str
            The sensor ("T1").

        Returns
        -------
        numpy.ndarray
            (T, 2) positions (mm).
        """
        return self.positions_mm[:, self.sensors.index(name)]


def ema_recording(result, sample_rate_hz=None, sensors=EMA_SENSORS) -> EmaRecording:
    """The tracked nodes as virtual EMA sensors.

    Parameters
    ----------
    result : SimulationResult
        The run.
    sample_rate_hz : float, optional
        Resample (linear interpolation) to this rate (Hz), e.g. 200 or 250 like many EMA
        systems; default the records' own rate (1 kHz).
    sensors : sequence of str
        The sensor names, one per tracked node, front to back ("T1" … "T4").

    Returns
    -------
    EmaRecording

    Raises
    ------
    ValueError
        For a rate that is not finite and > 0, or a wrong number of names.
    """
    t = np.asarray(result.time_s, float)
    p = result.tracked_path_mm()
    native = 1.0 / float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    if sample_rate_hz is None:
        rate = native
    else:
        rate = float(sample_rate_hz)
        if not np.isfinite(rate) or rate <= 0:
            raise ValueError(f"sample_rate_hz={sample_rate_hz!r} must be a finite rate > 0 Hz")
        new_t = np.arange(0.0, t[-1] + 0.5 / rate, 1.0 / rate)
        new_t = new_t[new_t <= t[-1] + 1e-12]
        p = np.stack([np.stack([np.interp(new_t, t, p[:, j, d]) for d in range(2)], axis=1)
                      for j in range(p.shape[1])], axis=1)
        t = new_t
    if len(sensors) != p.shape[1]:
        raise ValueError(f"sensors: {p.shape[1]} names needed, got {list(sensors)}")
    meta = {"sequence": result.sequence, "palate": str(bool(result.palate)).lower(),
            "sensors": ", ".join(f"{s} = node {j + 1} (mesh node {int(n)})"
                                 for j, (s, n) in enumerate(zip(sensors, result.tracked_nodes))),
            "units": "mm, s",
            "frame": "midsagittal; x towards the back of the head, y up; sensors front to back"}
    return EmaRecording(time_s=t, positions_mm=p, sensors=tuple(sensors), sample_rate_hz=rate,
                        meta=meta)


def write_ema_csv(result, path, *, sample_rate_hz=None, sensors=EMA_SENSORS, stage=None) -> Path:
    """Write the tracked nodes as virtual EMA sensors.

    The file holds header lines ``# key: value`` (source, sample_rate_hz, sequence, sensors,
    units, frame), then ``time_s, T1_x_mm, T1_y_mm, …, T4_y_mm``.

    Parameters
    ----------
    result : SimulationResult
        The run.
    path : str or pathlib.Path
        The file; it appears only when complete.
    sample_rate_hz : float, optional
        Resample to this rate (Hz; :func:`ema_recording`).
    sensors : sequence of str
        The sensor names.
    stage : OutputStage, optional
        Leave the file to this stage to commit.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    rec = ema_recording(result, sample_rate_hz, sensors)
    names = ["time_s"] + [f"{s}_{d}_mm" for s in rec.sensors for d in ("x", "y")]
    table = np.column_stack([rec.time_s, rec.positions_mm.reshape(len(rec.time_s), -1)])
    comments = ["source: tongue_ti virtual EMA sensors (simulated tracked dorsal nodes)",
                f"sample_rate_hz: {rec.sample_rate_hz:g}"]
    comments += [f"{k}: {v}" for k, v in rec.meta.items()] + _partial_note(result)
    return _write_table(path, stage, names, table, comments)


def read_ema_csv(path) -> EmaRecording:
    """Read sensor tracks from a file of :func:`write_ema_csv` (or any CSV with a ``time_s``
    column and ``NAME_x_mm, NAME_y_mm`` pairs).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    EmaRecording
    """
    meta = {}
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            key, _, value = line[1:].strip().partition(":")
            meta[key.strip()] = value.strip()
    cols = read_csv(path)
    sensors = tuple(n[:-5] for n in cols if n.endswith("_x_mm"))
    pos = np.stack([np.column_stack([cols[f"{s}_x_mm"], cols[f"{s}_y_mm"]]) for s in sensors], axis=1)
    t = cols["time_s"]
    rate = float(meta.pop("sample_rate_hz", 1.0 / np.median(np.diff(t)) if len(t) > 1 else 0.0))
    return EmaRecording(time_s=t, positions_mm=pos, sensors=sensors, sample_rate_hz=rate, meta=meta)


# --------------------------------------------------------------------------------------------
# ParaView: VTK series and XDMF through meshio
# --------------------------------------------------------------------------------------------
def require_meshio():
    """The meshio module, which the VTK and XDMF exports need.

    Returns
    -------
    module

    Raises
    ------
    MissingDependency
        When meshio is not installed (the message says ``pip install 'tongue_ti[export]'``).
    """
    try:
        import meshio
    except ImportError:
        raise MissingDependency(f"the VTK/XDMF export needs meshio: {MESHIO_HINT}") from None
    return meshio


def _frames(result, every):
    every = int(every)
    if every < 1:
        raise ValueError(f"every={every!r} must be a whole number >= 1")
    idx = list(range(0, len(result.time_s), every))
    if idx[-1] != len(result.time_s) - 1:
        idx.append(len(result.time_s) - 1)
    return idx


def _pad3(a):
    return np.column_stack([a, np.zeros(len(a))])


def _frame_data(result, i):
    disp = result.nodes_mm[i] - result.nodes_mm[0]
    point = {"displacement_mm": _pad3(disp), "contact_force_n": result.contact_force_n[i],
             "penetration_mm": result.penetration_mm[i]}
    cell = {"youngs_modulus_pa": [result.youngs_modulus_pa[i]]}
    return point, cell


def _quads(model):
    if model is None:
        from ..model.params import TongueModel

        model = TongueModel.default()
    return np.asarray(model.mesh.quads)


def write_vtk(result, directory, *, stem=None, every=1, model=None, stage=None) -> Path:
    """Write a ParaView time series: one ``.pvd`` file and a ``.vtu`` file per frame.

    The frames hold the node positions (mm), point data ``displacement_mm`` (from the first
    frame), ``contact_force_n`` and ``penetration_mm``, and cell data
    ``youngs_modulus_pa``; the ``.pvd`` gives their times (s).  Needs meshio.

    Parameters
    ----------
    result : SimulationResult
        The run.
    directory : str or pathlib.Path
        The folder to write into.
    stem : str, optional
        The files' stem (default the sequence, else "result"): ``<stem>.pvd``,
        ``<stem>_NNNN.vtu``.
    every : int
        Keep one record in ``every`` (records are 1 ms apart; the last is always kept).
    model : TongueModel, optional
        The run's tongue, for its quads (default: the shipped one).
    stage : OutputStage, optional
        Leave the files to this stage to commit.

    Returns
    -------
    pathlib.Path
        The ``.pvd`` file.
    """
    meshio = require_meshio()
    directory = Path(directory)
    stem = stem or result.sequence or "result"
    quads = _quads(model)
    own = OutputStage() if stage is None else None
    staging = stage or own
    try:
        entries = []
        for k, i in enumerate(_frames(result, every)):
            name = f"{stem}_{k:04d}.vtu"
            point, cell = _frame_data(result, i)
            mesh = meshio.Mesh(_pad3(result.nodes_mm[i]), [("quad", quads)], point_data=point,
                               cell_data=cell)
            meshio.write(staging.path(directory / name), mesh, file_format="vtu")
            entries.append(f'    <DataSet timestep="{float(result.time_s[i])!r}" part="0" '
                           f'file="{name}"/>')
        pvd = directory / f"{stem}.pvd"
        text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                + "\n".join(entries) + "\n  </Collection>\n</VTKFile>\n")
        staging.path(pvd).write_text(text, encoding="utf-8")  # last: it names the frames
    except BaseException:
        _finish(own, ok=False)
        raise
    _finish(own)
    return pvd


def write_xdmf(result, path, *, every=1, model=None, stage=None) -> Path:
    """Write one ``.xdmf`` file for ParaView (data inline, no HDF5 file).

    It holds the first frame's geometry and, per written record, ``displacement_mm`` (use
    ParaView's *Warp By Vector*), ``contact_force_n``, ``penetration_mm`` and the cells'
    ``youngs_modulus_pa``.  Needs meshio.

    Parameters
    ----------
    result : SimulationResult
        The run.
    path : str or pathlib.Path
        The file.
    every : int
        Keep one record in ``every`` (the last is always kept).
    model : TongueModel, optional
        The run's tongue, for its quads (default: the shipped one).
    stage : OutputStage, optional
        Leave the file to this stage to commit.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    meshio = require_meshio()
    quads = _quads(model)
    tmp, own = _staged(path, stage)
    try:
        with meshio.xdmf.TimeSeriesWriter(str(tmp), data_format="XML") as w:
            w.write_points_cells(result.nodes_mm[0], [("quad", quads)])
            for i in _frames(result, every):
                point, cell = _frame_data(result, i)
                w.write_data(float(result.time_s[i]), point_data=point, cell_data=cell)
    except BaseException:
        _finish(own, ok=False)
        raise
    _finish(own)
    return Path(path)
