"""SimulationResult: recorded arrays of one run and its measures (docs/model.md, Measured outcomes).

Definitions shared by tests, notebooks and reports:

* *closure*: the interval during which at least one dorsal node touches the palate: it
  penetrates (p > 0) or lies within CLOSURE_DISTANCE_MM = 0.1 mm of it, the paper's contact
  tolerance (§2.2.4) and the contact region's (``postures.CONTACT_TOLERANCE_MM``).  The onset
  is where the dorsum first comes within 0.1 mm, on its way in, as long as a real contact
  follows.  A smaller touch distance put the onset on the first bounce: the dorsum reaches the
  palate at 0.2–0.5 m/s, grazes it and bounces off by 0.02–0.2 mm for a few milliseconds, and
  whether the first graze came within 10 µm (the distance used before S21) changed with the
  time step, moving [aka]'s onset by 4–19 ms and node 3's slide by 0.7–5 mm between dt = 0.5
  and 0.25 ms; at 0.1 mm the approach, which is resolved at either dt, decides
  (research/model_research.md S21).  Stretches with real contact (p > 0) separated by up to 15 ms
  are one closure (a bounce at first touch), and a graze (within the touch distance, no
  penetration) up to 15 ms before or after a closure joins it, and so does a graze up to 15 ms
  before or after that one, and so on (the dorsum chatters against the palate as it arrives);
* *slide*: a tracked node's displacement between closure onset and release; *forward slide*
  is its −Δx component (x grows posteriorly).  Onset and release are the instants the smallest
  palate distance crosses CLOSURE_DISTANCE_MM, interpolated linearly between the two records
  around them, and the tracked nodes are interpolated there too: the tongue still moves
  ~0.2 mm/ms when it reaches the palate, so taking the first record in contact made a slide
  jump by up to 0.5 mm when the onset moved by one record (1 ms) with dt;
* *loop orientation*: the sign of the signed (shoelace) area of the node's path; positive is
  counter-clockwise in the figure frame, the paper's "forward loop".  A path that encloses less
  than LOOP_MIN_AREA_MM2 = 0.05 mm² or spans less than LOOP_MIN_EXTENT_MM = 0.1 mm has no
  orientation ("none"): last-bit differences between machines and the solver's 1e-3 mm Newton
  tolerance move an area by up to about that much (a 5 mm path by 0.01 mm: the edge band of
  judges.EDGE_BAND), and a node that moves less than the paper's 0.1 mm contact tolerance makes
  no loop to speak of (with every λ at 0.4 × rest the paths span 0.3 µm, area 1e-9 mm²).
  (With these values a closed path within 0.1 mm encloses at most 0.01 mm², so the extent test
  only states the second reason; it matters if LOOP_MIN_AREA_MM2 is lowered.)
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from ..model.muscles import MUSCLES

N_TRACKED = 4  # tracked nodes 1-4, front to back (model.TRACKED_COLUMNS)
CLOSURE_GAP_S = 0.015  # contact gaps up to this long do not end a closure (a bounce)
CLOSURE_DISTANCE_MM = 0.1  # a dorsal node within 0.1 mm of the palate touches it (module docstring)
# a loop smaller than either has no orientation (module docstring, *loop orientation*)
LOOP_MIN_AREA_MM2 = 0.05
LOOP_MIN_EXTENT_MM = 0.1


@dataclass(eq=False)
class SimulationResult:
    """The records of one simulation (T records, every 1 ms by default) and its measures.

    What :func:`tongue_ti.engine.simulate` returns, and :meth:`load` reads back.  The measures
    (:attr:`closure_s`, :meth:`forward_slide_mm`, :meth:`loop_orientation`, …) follow the
    definitions of the module docstring; :attr:`ok` and :meth:`quality_warnings` say how far
    to trust the run.

    Attributes
    ----------
    time_s : numpy.ndarray
        (T,) record times (s).
    nodes_mm : numpy.ndarray
        (T, N, 2) node positions (mm; N = 221 for the default mesh).
    muscle_force_n : numpy.ndarray
        (T, 7) each muscle's force (N), in the order GGp, GGa, HG, STY, SL, IL, VERT.
    contact_force_n : numpy.ndarray
        (T, N) normal palate force on each node (N; zero off the dorsum).
    penetration_mm : numpy.ndarray
        (T, N) each node's penetration into the palate (mm; > 0 in contact).
    youngs_modulus_pa : numpy.ndarray
        (T, n_elements) each element's Young's modulus (Pa), stiffened by activation.
    lambda_mm : numpy.ndarray
        (T, 7) the command: each muscle's threshold length λ (mm).
    tracked_nodes : tuple of int
        The four tracked node ids of Figures 6–9, front to back (node 1 … node 4).
    dt_s : float
        The integration time step (s).
    sequence : str
        The sequence simulated ("aka"; "" for a command given otherwise).
    palate : bool
        Whether tongue–palate contact was on.
    config : dict
        The run's settings (``config["params"]``: the :class:`tongue_ti.model.ModelParams`
        fields; timing, targets), what :func:`tongue_ti.engine.config.config_from_result` writes.
    stats : dict
        Solver statistics (steps, CG and Newton iterations, the worst Gauss-point Jacobian
        ratio, and for a partial result the failure).
    palate_distance_mm : numpy.ndarray or None
        (T,) the smallest signed distance of a dorsal node to the palate (mm; negative:
        penetration); None without a palate or from files written before it existed.
    """

    time_s: np.ndarray
    nodes_mm: np.ndarray
    muscle_force_n: np.ndarray
    contact_force_n: np.ndarray
    penetration_mm: np.ndarray
    youngs_modulus_pa: np.ndarray
    lambda_mm: np.ndarray
    tracked_nodes: tuple
    dt_s: float
    sequence: str = ""
    palate: bool = True
    config: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    palate_distance_mm: np.ndarray | None = None

    # -- closure and slides -------------------------------------------------------------------
    @property
    def in_contact(self) -> np.ndarray:
        """(T,) True where at least one dorsal node penetrates the palate."""
        return (self.penetration_mm > 0).any(axis=1)

    @property
    def touching(self) -> np.ndarray:
        """(T,) True where a dorsal node penetrates or lies within CLOSURE_DISTANCE_MM of
        the palate."""
        c = self.in_contact
        d = self.palate_distance_mm
        if d is None:
            return c
        d = np.asarray(d, float)
        return c | (np.isfinite(d) & (d <= CLOSURE_DISTANCE_MM))

    @property
    def closure_index(self):
        """(onset, release) record indices of the longest contact interval, or None.  Contact
        intervals separated by gaps shorter than CLOSURE_GAP_S are one closure: at first touch
        a node can bounce off the palate for a millisecond, and splitting the closure there
        would move its onset (and every slide) by the distance the tongue travels meanwhile.
        Stretches where the dorsum only comes near the palate (``touching``) without any
        penetration are not contact."""
        c = self.in_contact
        if not c.any():
            return None
        near = self.touching
        edges = np.diff(np.concatenate([[0], near.astype(int), [0]]))
        starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
        real = np.array([c[a: z + 1].any() for a, z in zip(starts, ends)])
        t = self.time_s

        def close(z, a):  # stretch ending at record z and one starting at a are one closure
            return t[a] - t[z] <= CLOSURE_GAP_S + 1e-12

        # stretches with real contact, short gaps bridged
        rs, re_ = starts[real], ends[real]
        keep_s, keep_e = [rs[0]], [re_[0]]
        for a, z in zip(rs[1:], re_[1:]):
            if close(keep_e[-1], a):
                keep_e[-1] = z
            else:
                keep_s.append(a)
                keep_e.append(z)
        # then the grazes (within CLOSURE_DISTANCE_MM, no penetration) that follow one another
        # at most CLOSURE_GAP_S apart up to a closure, or away from it, join it: the dorsum
        # chatters against the palate as it arrives (grazes and bounces of 0.05–0.4 mm for
        # ~15 ms), and which of those grazes happened to penetrate changed with the time step
        # (research/model_research.md S21)
        graze_s, graze_e = starts[~real], ends[~real]
        for k in range(len(keep_s)):
            for a, z in zip(graze_s[::-1], graze_e[::-1]):  # back from the closure's onset
                if z < keep_s[k] and close(z, keep_s[k]):
                    keep_s[k] = a
            for a, z in zip(graze_s, graze_e):  # on from its release
                if a > keep_e[k] and close(keep_e[k], a):
                    keep_e[k] = z
        keep_s, keep_e = np.array(keep_s), np.array(keep_e)
        k = int(np.argmax(keep_e - keep_s))
        return int(keep_s[k]), int(keep_e[k])

    def _crossing(self, i_out, i_in):
        """Fraction of the way from record i_out (not touching) to the adjacent record i_in
        (touching) at which the palate distance reaches CLOSURE_DISTANCE_MM (1 where it is
        not recorded)."""
        d = self.palate_distance_mm
        if d is None:
            return 1.0
        d_out, d_in = float(d[i_out]), float(d[i_in])
        if not (np.isfinite(d_out) and np.isfinite(d_in)) or d_out <= d_in:
            return 1.0
        return float(np.clip((d_out - CLOSURE_DISTANCE_MM) / (d_out - d_in), 0.0, 1.0))

    def _closure_ends(self):
        """((onset s, release s), tracked nodes at onset (4, 2), at release (4, 2)), the ends
        interpolated between records (module docstring), or None without closure."""
        idx = self.closure_index
        if idx is None:
            return None
        a, z = idx
        t, p = self.time_s, self.tracked_path_mm()
        ends = []
        for inside, outside in ((a, a - 1), (z, z + 1)):
            if 0 <= outside < len(t):
                f = self._crossing(outside, inside)  # from outside towards inside
                ends.append((t[outside] + f * (t[inside] - t[outside]),
                             p[outside] + f * (p[inside] - p[outside])))
            else:
                ends.append((t[inside], p[inside]))
        (t_on, p_on), (t_off, p_off) = ends
        return (float(t_on), float(t_off)), p_on, p_off

    @property
    def closure_s(self):
        """(onset, release) s, interpolated between records; NaN without closure."""
        ends = self._closure_ends()
        if ends is None:
            return (float("nan"), float("nan"))
        return ends[0]

    def tracked_path_mm(self, node=None) -> np.ndarray:
        """Positions of the tracked nodes over the run.

        Parameters
        ----------
        node : int, optional
            One node id (any node, not only a tracked one).

        Returns
        -------
        numpy.ndarray
            (T, 4, 2) positions (mm) of the tracked nodes, front to back, or (T, 2) of ``node``.
        """
        ids = list(self.tracked_nodes) if node is None else node
        return self.nodes_mm[:, ids]

    def tracked_speed_mm_s(self) -> np.ndarray:
        """Speed of each tracked node.

        Returns
        -------
        numpy.ndarray
            (T, 4) speeds (mm/s), by central differences of the records.
        """
        return np.linalg.norm(np.gradient(self.tracked_path_mm(), self.time_s, axis=0), axis=2)

    def slide_mm(self) -> np.ndarray:
        """Displacement of each tracked node from closure onset to release.

        Returns
        -------
        numpy.ndarray
            (4, 2) displacements (mm; x + backward, y + up); NaN without closure.
        """
        ends = self._closure_ends()
        if ends is None:
            return np.full((len(self.tracked_nodes), 2), np.nan)
        return ends[2] - ends[1]

    def slide_path_length_mm(self) -> np.ndarray:
        """How far each tracked node travelled from closure onset to release, whatever the
        direction (not the slide: :meth:`forward_slide_mm`).

        Returns
        -------
        numpy.ndarray
            (4,) path lengths (mm); NaN without closure.
        """
        ends = self._closure_ends()
        if ends is None:
            return np.full(len(self.tracked_nodes), np.nan)
        a, z = self.closure_index
        p = np.concatenate([ends[1][None], self.tracked_path_mm()[a: z + 1], ends[2][None]])
        return np.linalg.norm(np.diff(p, axis=0), axis=2).sum(axis=0)

    def forward_slide_mm(self) -> np.ndarray:
        """**The slide**: each tracked node's forward (−x) displacement from closure onset to
        release, the closure being the contact of any dorsal node with the palate.

        Every claim, table and figure uses this one measure: its sign is the slide's direction,
        its magnitude the slide's size (docs/model.md, Measured outcomes);
        :meth:`slide_path_length_mm` is the distance travelled.

        Returns
        -------
        numpy.ndarray
            (4,) slides (mm), node 1 … node 4: > 0 forward, < 0 backward; NaN without closure.
        """
        return -self.slide_mm()[:, 0]

    def signed_loop_area_mm2(self) -> np.ndarray:
        """Signed (shoelace) area of each tracked node's whole path, closed back to its start.

        Returns
        -------
        numpy.ndarray
            (4,) areas (mm²): positive is counter-clockwise, the forward loop in this frame.
        """
        p = self.tracked_path_mm()
        x, y = p[..., 0], p[..., 1]
        return 0.5 * np.sum(x * np.roll(y, -1, axis=0) - np.roll(x, -1, axis=0) * y, axis=0)

    def loop_orientation(self) -> list:
        """The orientation of each tracked node's loop.

        Returns
        -------
        list of str
            Per tracked node, front to back: "counter-clockwise" (the forward loop),
            "clockwise" or "none", the last when the path's absolute signed area is below
            :data:`LOOP_MIN_AREA_MM2` or its extent (the larger side of its bounding box) below
            :data:`LOOP_MIN_EXTENT_MM` (module docstring).
        """
        extent = np.ptp(self.tracked_path_mm(), axis=0).max(axis=-1)
        return ["none" if not (abs(a) >= LOOP_MIN_AREA_MM2 and e >= LOOP_MIN_EXTENT_MM)
                else "counter-clockwise" if a > 0 else "clockwise"
                for a, e in zip(self.signed_loop_area_mm2(), extent)]

    def first_move_after_release_mm(self, window_s=0.02) -> np.ndarray:
        """Displacement of each tracked node just after the release.

        Parameters
        ----------
        window_s : float
            How long after the release (s; 0.02).

        Returns
        -------
        numpy.ndarray
            (4, 2) displacements (mm); NaN without closure.
        """
        ends = self._closure_ends()
        if ends is None:
            return np.full((len(self.tracked_nodes), 2), np.nan)
        (_, t_off), _, p_off = ends
        j = min(len(self.time_s) - 1, int(np.searchsorted(self.time_s, t_off + window_s)))
        return self.tracked_path_mm()[j] - p_off

    def max_penetration_mm(self) -> float:
        """The largest penetration of any node into the palate over the run (mm)."""
        return float(self.penetration_mm.max())

    def penetration_oscillation_mm(self) -> float:
        """The contact's "oscillation" of paper §2.2.4: the largest peak-to-peak swing (mm) of
        a contacting node's penetration over 5 ms windows during the closure (0 without
        closure)."""
        idx = self.closure_index
        if idx is None:
            return 0.0
        pen = self.penetration_mm[idx[0]: idx[1] + 1]
        dt = float(np.median(np.diff(self.time_s)))
        w = max(2, int(round(0.005 / dt)))
        worst = 0.0
        for k in range(0, max(1, len(pen) - w + 1)):
            seg = pen[k: k + w]
            active = (seg > 0).all(axis=0)
            if active.any():
                worst = max(worst, float(np.ptp(seg[:, active], axis=0).max()))
        return worst

    def peak_muscle_force_n(self) -> dict:
        """{muscle: its largest force over the run (N)}, GGp … VERT."""
        return {m: float(self.muscle_force_n[:, k].max()) for k, m in enumerate(MUSCLES)}

    def summary(self) -> dict:
        """The run's main measures as a JSON-able dict: sequence, palate, dt_s, the
        :meth:`quality` fields, ``closure_onset_ms`` / ``closure_release_ms``, ``slide_mm``,
        ``forward_slide_mm``, ``loop_orientation``, ``peak_muscle_force_n`` (N) and
        ``max_penetration_mm``."""
        on, off = self.closure_s
        return {
            "sequence": self.sequence, "palate": self.palate, "dt_s": self.dt_s, **self.quality(),
            "closure_onset_ms": 1e3 * on, "closure_release_ms": 1e3 * off,
            "slide_mm": self.slide_mm().tolist(), "forward_slide_mm": self.forward_slide_mm().tolist(),
            "loop_orientation": self.loop_orientation(),
            "peak_muscle_force_n": self.peak_muscle_force_n(),
            "max_penetration_mm": self.max_penetration_mm(),
        }

    # -- how far to trust it ---------------------------------------------------------------
    @property
    def worst_jacobian_ratio(self):
        """The smallest Gauss-point det J / rest over the run (≤ 0: an element folded), or None
        when the file predates the measure."""
        w = self.stats.get("worst_jacobian_ratio")
        return None if w is None else float(w)

    @property
    def folded(self) -> bool:
        """True when an element folded somewhere in the run (worst Gauss-point det J ratio ≤ 0):
        the tissue near it is not trustworthy."""
        w = self.worst_jacobian_ratio
        return w is not None and w <= 0

    @property
    def unconverged_steps(self) -> int:
        """Time steps whose Newton iterations stopped at ``newton_iterations`` unconverged."""
        return int(self.stats.get("unconverged_steps", 0))

    @property
    def split_steps(self) -> int:
        """Time steps the incremental-potential step split into sub-steps (0 with the Newton
        step); a split step converged, so it does not make the result less trustworthy."""
        return int(self.stats.get("split_steps", 0))

    @property
    def partial(self) -> bool:
        """True for the records before a failure (``SimulationDiverged.partial``)."""
        return bool(self.stats.get("partial", False))

    @property
    def failed_at_ms(self):
        """Simulated time of the failure of a partial result (ms), else None."""
        t = self.stats.get("failed_at_s")
        return None if t is None else 1e3 * float(t)

    @property
    def cg_residual_met(self) -> bool:
        """True when every CG solve of the run met ``cg_tol`` (its largest relative residual,
        ``stats["worst_cg_residual"]``, is not above it; True when the file lacks either).  A
        Newton step is judged converged by the size of its correction, which means nothing
        when the solve behind it stopped at ``max_cg_iterations`` short of its tolerance."""
        worst = self.stats.get("worst_cg_residual")
        tol = self.config.get("params", {}).get("cg_tol")
        return worst is None or tol is None or float(worst) <= float(tol)

    @property
    def ok(self) -> bool:
        """True when the run finished, no element folded, every Newton step converged and
        every CG solve met its tolerance."""
        return not (self.partial or self.folded or self.unconverged_steps
                    or not self.cg_residual_met)

    def quality(self) -> dict:
        """``ok``, ``folded``, ``worst_jacobian_ratio``, ``unconverged_steps``, ``split_steps``
        and, for a partial result, ``failed_at_ms`` (the sweep CSV's quality columns)."""
        out = {"ok": self.ok, "folded": self.folded,
               "worst_jacobian_ratio": self.worst_jacobian_ratio,
               "unconverged_steps": self.unconverged_steps, "split_steps": self.split_steps}
        if self.partial:
            out["failed_at_ms"] = self.failed_at_ms
        return out

    def quality_warnings(self) -> list:
        """One short sentence per reason not to trust the result (empty when ``ok``)."""
        out = []
        if self.partial:
            why = str(self.stats.get("failure", ""))
            out.append(f"partial: {why}" if why.startswith(("interrupted", "terminated")) else
                       f"partial: the run failed at t = {self.failed_at_ms:.2f} ms")
        if self.folded:
            stats = self.stats
            out.append(f"element {int(stats.get('worst_jacobian_element', -1))} folded (Gauss-"
                       f"point det J / rest {self.worst_jacobian_ratio:+.2f} at "
                       f"{1e3 * float(stats.get('worst_jacobian_time_s', float('nan'))):.0f} ms): "
                       "the tissue near it is not trustworthy")
        if self.unconverged_steps:
            n_iter = self.config.get("params", {}).get("newton_iterations", "?")
            out.append(f"Newton did not converge in {self.unconverged_steps} of "
                       f"{int(self.stats.get('steps', 0))} steps (newton_iterations={n_iter})")
        if not self.cg_residual_met:
            par = self.config.get("params", {})
            out.append(f"CG solves stopped above cg_tol={par.get('cg_tol')} (worst relative "
                       f"residual {float(self.stats['worst_cg_residual']):.3g}, "
                       f"max_cg_iterations={par.get('max_cg_iterations', '?')}): the Newton "
                       "steps that they ended are not known to be solved")
        return out

    # -- exports (tongue_ti.engine.export) -----------------------------------------------------------
    def summary_row(self) -> dict:
        """The summary measures as one flat {column: value} row (units in the names)."""
        from .export import summary_row

        return summary_row(self)

    def to_csv(self, path):
        """Write the time series as CSV (:func:`tongue_ti.engine.export.write_csv`).

        Parameters
        ----------
        path : str or pathlib.Path
            The CSV file: one row per record with the time, the tracked nodes' x/y (mm), the
            muscle forces (N) and λ (mm), and the contact.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        from .export import write_csv

        return write_csv(self, path)

    def to_ema_csv(self, path, sample_rate_hz=None):
        """Write the tracked nodes as virtual EMA sensors T1–T4, front to back
        (:func:`tongue_ti.engine.export.write_ema_csv`).

        Parameters
        ----------
        path : str or pathlib.Path
            The CSV file.
        sample_rate_hz : float, optional
            Resample to this rate (Hz); default: the records' own times.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        from .export import write_ema_csv

        return write_ema_csv(self, path, sample_rate_hz=sample_rate_hz)

    def to_vtk(self, directory, every=1):
        """Write a ParaView time series (``.pvd`` + ``.vtu`` frames); needs meshio
        (:func:`tongue_ti.engine.export.write_vtk`).

        Parameters
        ----------
        directory : str or pathlib.Path
            The folder to write into.
        every : int
            Write every ``every``-th record (1: all).

        Returns
        -------
        pathlib.Path
            The ``.pvd`` file.
        """
        from .export import write_vtk

        return write_vtk(self, directory, every=every)

    def to_xdmf(self, path, every=1):
        """Write one XDMF file for ParaView (first-frame geometry + displacement); needs meshio
        (:func:`tongue_ti.engine.export.write_xdmf`).

        Parameters
        ----------
        path : str or pathlib.Path
            The ``.xdmf`` file (data inline, no HDF5 file).
        every : int
            Write every ``every``-th record (1: all).

        Returns
        -------
        pathlib.Path
            The file written.
        """
        from .export import write_xdmf

        return write_xdmf(self, path, every=every)

    # -- persistence --------------------------------------------------------------------------
    def save(self, path):
        """Write the result as a .npz archive (arrays exact, metadata as JSON).

        A partial result says so in its metadata (``partial``, ``failed_at_ms``).

        Parameters
        ----------
        path : str or pathlib.Path
            The file (NumPy adds ``.npz`` when the name lacks it).
        """
        meta = {"tracked_nodes": list(map(int, self.tracked_nodes)), "dt_s": self.dt_s,
                "sequence": self.sequence, "palate": self.palate, "config": self.config,
                "stats": self.stats}
        if self.partial:
            meta.update(partial=True, failed_at_ms=self.failed_at_ms,
                        failure=self.stats.get("failure", ""))
        extra = {}
        if self.palate_distance_mm is not None:
            extra["palate_distance_mm"] = self.palate_distance_mm
        np.savez_compressed(path, time_s=self.time_s, nodes_mm=self.nodes_mm,
                            muscle_force_n=self.muscle_force_n, contact_force_n=self.contact_force_n,
                            penetration_mm=self.penetration_mm,
                            youngs_modulus_pa=self.youngs_modulus_pa, lambda_mm=self.lambda_mm,
                            meta=np.array(json.dumps(meta)), **extra)

    @staticmethod
    def load(path) -> "SimulationResult":
        """Read a result written by :meth:`save` (or ``tongue-ti simulate --out``).

        Parameters
        ----------
        path : str or pathlib.Path
            The .npz file.

        Returns
        -------
        SimulationResult

        Raises
        ------
        tongue_ti.errors.InputError
            For a missing file, a file that is not a .npz archive (a text file, a truncated
            download), an archive of other arrays, or arrays that do not fit together (shapes,
            non-finite values, times that do not increase); the message names the file and
            what was expected.
        """
        import zipfile
        import zlib

        from ..errors import InputError

        expected = "a .npz file written by SimulationResult.save (tongue-ti simulate --out)"

        def bad(problem):
            return InputError("SimulationResult.load path", str(path), expected, problem)

        names = ("time_s", "nodes_mm", "muscle_force_n", "contact_force_n", "penetration_mm",
                 "youngs_modulus_pa", "lambda_mm")
        try:
            z = np.load(path, allow_pickle=False)
        except FileNotFoundError:
            raise bad("does not exist") from None
        except IsADirectoryError:
            raise bad("is a directory") from None
        except (ValueError, OSError, EOFError, zipfile.BadZipFile):
            # numpy takes anything that is neither a zip nor a .npy for a pickle
            with open(path, "rb") as fh:
                head = fh.read(512)
            if not head:
                raise bad("is empty") from None
            if head.startswith(b"PK"):
                raise bad("is a truncated or damaged .npz archive") from None
            text = b"\0" not in head
            raise bad("is a text file, not a .npz archive" if text
                      else "is not a .npz archive") from None
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise bad("holds a single array (.npy), not a saved result")
        try:
            with z:
                missing = [k for k in ("meta", *names) if k not in z.files]
                if missing:
                    raise bad(f"is a .npz of other arrays (missing {', '.join(missing)}; it has "
                              f"{', '.join(z.files[:8]) or 'none'})")
                meta = json.loads(str(z["meta"]))
                arrays = {k: z[k] for k in names}
                if "palate_distance_mm" in z.files:
                    arrays["palate_distance_mm"] = z["palate_distance_mm"]
                result = SimulationResult(tracked_nodes=tuple(meta["tracked_nodes"]),
                                          dt_s=meta["dt_s"], sequence=meta["sequence"],
                                          palate=meta["palate"], config=meta["config"],
                                          stats=meta["stats"], **arrays)
        except InputError:
            raise
        except (KeyError, TypeError, json.JSONDecodeError) as exc:
            raise bad(f"has unreadable metadata ({type(exc).__name__}: {exc})") from None
        except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise bad(f"is damaged or truncated ({type(exc).__name__})") from None
        problem = _record_problem(result)
        if problem:
            raise bad(problem)
        return result


def _record_problem(result) -> str | None:
    """What is wrong with a loaded result's arrays (shapes that do not fit T records of N nodes,
    non-finite values, times that do not increase), or None: a file that a measure would read
    wrong (10 force rows for 461 records gave wrong peak forces, ok) or fail on later."""
    t = np.asarray(result.time_s)
    if t.ndim != 1 or t.size == 0:
        return f"has time_s of shape {t.shape}: expected (T,) with T >= 1 records"
    T = t.size
    x = np.asarray(result.nodes_mm)
    if x.ndim != 3 or x.shape[0] != T or x.shape[2] != 2 or x.shape[1] == 0:
        return f"has nodes_mm of shape {x.shape}: expected ({T}, N, 2) for {T} records"
    N = x.shape[1]
    expected = {"muscle_force_n": (T, len(MUSCLES)), "lambda_mm": (T, len(MUSCLES)),
                "contact_force_n": (T, N), "penetration_mm": (T, N)}
    for name, shape in expected.items():
        got = np.shape(getattr(result, name))
        if got != shape:
            return f"has {name} of shape {got}: expected {shape} for {T} records of {N} nodes"
    E = np.shape(result.youngs_modulus_pa)
    if len(E) != 2 or E[0] != T or E[1] == 0:
        return f"has youngs_modulus_pa of shape {E}: expected ({T}, n_elements) for {T} records"
    d = result.palate_distance_mm
    if d is not None and np.shape(d) != (T,):
        return f"has palate_distance_mm of shape {np.shape(d)}: expected ({T},)"
    for name in ("time_s", "nodes_mm", "muscle_force_n", "contact_force_n", "penetration_mm",
                 "youngs_modulus_pa", "lambda_mm"):
        a = np.asarray(getattr(result, name))
        if not np.issubdtype(a.dtype, np.number):
            return f"has non-numeric values in {name} (dtype {a.dtype})"
        if not np.isfinite(a).all():
            bad = int(a.size - np.isfinite(a).sum())
            return f"has non-finite values in {name} ({bad} of {a.size})"
    if d is not None and (not np.issubdtype(np.asarray(d).dtype, np.number)
                          or np.isinf(d).any()):  # (NaN: no dorsal node under the palate)
        return "has infinite or non-numeric values in palate_distance_mm"
    if T > 1 and not (np.diff(t) > 0).all():
        return "has time_s that does not increase from record to record"
    dt = result.dt_s
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not (np.isfinite(dt) and dt > 0):
        return f"has dt_s={dt!r}: expected a time step > 0 s"
    tracked = result.tracked_nodes
    if (len(tracked) != N_TRACKED
            or not all(isinstance(n, int) and not isinstance(n, bool) and 0 <= n < N
                       for n in tracked)):
        return (f"has tracked_nodes {list(tracked)}: expected {N_TRACKED} node ids "
                f"in [0, {N})")
    return None
