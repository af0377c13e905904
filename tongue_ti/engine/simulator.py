"""The engine: :class:`Simulator` owns the kernel arrays of B simulations of one model and
runs them.

λ schedules in, recorded arrays out (:meth:`Simulator.result` reads one simulation's records
back as a :class:`~tongue_ti.engine.results.SimulationResult`).  The user-facing functions
(``simulate``, ``simulate_batch``, ``equilibrium``, ``equilibria`` in :mod:`tongue_ti.engine.simulate`)
build the schedules from targets and sequence strings (``tongue_ti.model.control``).  How a settle
runs is :class:`SettleSettings`, the one place of its time step, tolerance, ramp and damping.
Importing this module starts nothing: Taichi is initialised by the first ``Simulator``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..kernels.layout import STATUS_PAUSED
from ..model.muscles import MUSCLES, to_kernel_arrays
from ..runtime import ensure_init

N_MUSCLES = len(MUSCLES)


# status code of a simulation paused by Simulator.settle once it has settled (the kernel skips
# every simulation whose status is not 0; failures are > 0)
SETTLED = STATUS_PAUSED
# The Rayleigh α of a settle (1/s), whatever the model's: a static posture does not depend on the
# damping, and a settle reaches it fastest near critical damping of the relaxed tongue's lowest
# mode (2·ω₁ = 15 1/s, the model's α in its first releases).  The model's α = 55 1/s, set by the damping
# rule for moving postures, overdamps the soft postures' lowest modes into a creep (α/ω² ≈ 0.5 s
# for [u]): IL alone at 0.91 × rest took the whole 3 s without settling (0.95 s at 15 1/s).
# With 15 a settled posture does not depend on the model's α
SETTLE_ALPHA_PER_S = 15.0


@dataclass(frozen=True)
class SettleSettings:
    """How :meth:`Simulator.settle` settles a posture: the one place of a settle's settings.

    The defaults are those of every settled posture of the package (``tongue_ti.equilibria``,
    the calibration, the robustness grid): λ ramped over 0.1 s from rest, then held until every
    node is slower than 0.05 mm/s, 3 s at most, a 1 ms step, Rayleigh α 15 1/s.

    Parameters
    ----------
    dt_s : float
        The time step (s).
    tol_mm_s : float
        A simulation has settled when every node is slower than this (mm/s), its speed being
        its mean over the last check interval.
    max_time_s : float
        The longest a settle runs (s of simulated time).
    ramp_s : float
        The command ramps over this long (s) from the rest λ to the target (0: no ramp).
    check_every_s : float
        The interval (s) between two checks of the speeds.
    alpha_per_s : float or None
        The Rayleigh α (1/s) of the settle instead of the model's
        (:data:`SETTLE_ALPHA_PER_S`); None: the model's own.
    """

    dt_s: float = 1e-3
    tol_mm_s: float = 0.05
    max_time_s: float = 3.0
    ramp_s: float = 0.1
    check_every_s: float = 0.05
    alpha_per_s: float | None = SETTLE_ALPHA_PER_S

    def cache_key(self) -> tuple:
        """(time step s, tolerance mm/s): what the equilibrium disk cache's key holds of the
        settle (:func:`tongue_ti.engine.equilibrium_cache.key`'s ``settle``)."""
        return (self.dt_s, self.tol_mm_s)


class SimulationDiverged(RuntimeError):
    """A run whose state became non-finite or whose palate penetration ran away.

    ``reason`` is the message without the run's name (time, node and cause), ``time_s`` the
    simulated time of the failure (None when unknown) and ``partial`` the
    :class:`~tongue_ti.engine.results.SimulationResult` of the records before it (``simulate_batch``
    with ``on_failure="return"``; None otherwise)."""

    def __init__(self, message, *, reason=None, time_s=None, step=None, partial=None):
        super().__init__(message)
        self.reason = reason or message
        self.time_s, self.step, self.partial = time_s, step, partial


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`simulate_batch`: ``partial`` has, per spec, the
    :class:`~tongue_ti.engine.results.SimulationResult` of the records computed before the interrupt
    (``result.partial`` True, ``stats["failure"]`` says so), or None for a run not started."""

    def __init__(self, partial):
        super().__init__("interrupted")
        self.partial = partial


_MESH_CACHE: list = []  # [(mesh, (nu, thickness, density, inertia width), MeshArrays)], newest last


def mesh_key(params) -> tuple:
    """The parameters that fix the element matrices and the lumped mass.

    Parameters
    ----------
    params : ModelParams
        The model's parameters.

    Returns
    -------
    tuple of float
        (ν, thickness mm, density kg/m³, inertia width mm): simulations whose keys and meshes
        agree can share one :class:`Simulator`.
    """
    return (float(params.nu), float(params.thickness_mm), float(params.density_kg_m3),
            float(params.inertia_width_mm))


def prepared_mesh(mesh, params):
    """The kernels' mesh arrays (element matrices, lumped mass, supports) of a mesh.

    ``kernels.problem.prepare_mesh`` for a geometry.Mesh, kept for the last few (mesh, ν,
    thickness, density, inertia width): the element matrices cost ≈ 2.5 ms, 1–2 % of a
    simulation (the kernels only read them).

    Parameters
    ----------
    mesh : geometry.Mesh
        The rest mesh (the cache holds it by identity).
    params : ModelParams
        The parameters of :func:`mesh_key`.

    Returns
    -------
    kernels.problem.MeshArrays
        Shared by every caller with the same mesh and key: read it, do not write it.
    """
    from ..kernels.problem import prepare_mesh

    key = mesh_key(params)
    for entry in _MESH_CACHE:
        if entry[0] is mesh and entry[1] == key:
            return entry[2]
    nu, thickness_mm, density_kg_m3, width_mm = key
    arrays = prepare_mesh(mesh.nodes, mesh.quads, nu, thickness_mm, fixed_nodes=mesh.fixed_nodes,
                          floor_nodes=mesh.floor_nodes, density_kg_m3=density_kg_m3,
                          inertia_width_mm=width_mm)
    _MESH_CACHE.append((mesh, key, arrays))
    del _MESH_CACHE[:-4]
    return arrays


class Simulator:
    """B simulations of ``model`` advanced together by the fused Taichi step.

    Parameters
    ----------
    model : TongueModel
        The tongue: mesh, vocal tract, muscle layout and (unless ``models`` says otherwise)
        parameters of every simulation.
    batch : int
        The number of simulations B.
    palate : bool
        False: no palate contact (Figure 14).
    n_records : int
        Room for this many recorded states per simulation (:meth:`resize_records`).
    models : list of TongueModel, optional
        One model per simulation: same mesh and muscle layout, any parameters, but the same
        :func:`mesh_key` (ν, thickness, density and inertia width fix the element matrices
        and the lumped mass).
    rig : tongue_ti.model.jaw.JawRig, optional
        How the jaw and the hyoid carry the tongue (default :func:`~tongue_ti.model.jaw.jaw_rig`
        of ``model``); they move only where :meth:`set_motion` says.

    Raises
    ------
    ValueError
        When ``models`` does not give one model per simulation, or its models do not share
        mesh and :func:`mesh_key`.

    Notes
    -----
    ``state`` (a ``kernels.state.BatchState``) holds the kernel arrays: positions ``state.x``
    (B, N, 2) mm, muscle forces ``state.mforce`` (B, 7) N, moduli ``state.E`` (B, E) Pa and
    the records of the last :meth:`run`.
    """

    def __init__(self, model, batch=1, *, palate=True, n_records=1, models=None, rig=None):
        ensure_init()
        from ..kernels.state import BatchState, ContactArrays
        from ..model.jaw import jaw_rig
        from .motion import set_rig

        self.model = model
        self.models = list(models) if models is not None else [model] * batch
        if len(self.models) != batch:
            raise ValueError("models must give one model per simulation")
        p = model.params
        for m in self.models:
            if mesh_key(m.params) != mesh_key(p) or m.mesh is not model.mesh:
                raise ValueError("all simulations of a batch must share mesh, thickness, nu, "
                                 "density and inertia width")
            if m.params.jaw_carries != p.jaw_carries:
                raise ValueError("all simulations of a batch must share jaw_carries (one rig)")
        mesh = model.mesh
        self.mesh_arrays = prepared_mesh(mesh, p)
        muscles = to_kernel_arrays(model.muscles, mesh.n_elements)
        if palate:
            contact = ContactArrays(con_node=np.asarray(mesh.dorsal_nodes, np.int32),
                                    palate=np.ascontiguousarray(model.vocal_tract.palate, float))
        else:
            contact = ContactArrays.none()
            contact.con_node = np.asarray(mesh.dorsal_nodes, np.int32)
        self.palate = bool(palate)
        self.state = BatchState(self.mesh_arrays, muscles, contact, batch, n_records)
        for b, m in enumerate(self.models):
            self.state.set_params(m.params, rows=b)
            self.state.mpar[b, :, 0] = m.rho_n()
            self.state.mpar[b, :, 1] = m.force_cap_n()
            self.state.mpar[b, :, 2] = m.params.F_sat_n
        self.state.E[:] = p.E_passive_pa
        self.rig = rig if rig is not None else jaw_rig(model)
        set_rig(self.state, self.rig)
        self.batch = batch
        self.step_index = 0
        # each simulation's λ schedule as set (times s, λ mm), for result()'s command, and its
        # jaw and hyoid motion (a motion.Motion, or None: at rest)
        self.schedules = [None] * batch
        self.motions = [None] * batch
        self._last_run = None  # (dt s, rec_every, start step, end steps) of the last run()

    # -- set-up -------------------------------------------------------------------------------
    def set_schedule(self, b, times_s, lambdas_mm):
        """Set the muscle command λ(t) of simulation ``b``.

        Parameters
        ----------
        b : int
            The simulation.
        times_s : array_like, shape (K,)
            Increasing knot times (s); λ holds its last value after the last.
        lambdas_mm : array_like, shape (K, 7)
            λ (mm) of the seven muscles at each knot; λ(t) is piecewise linear between them.
        """
        times_s = np.asarray(times_s, float)
        lambdas_mm = np.asarray(lambdas_mm, float).reshape(len(times_s), N_MUSCLES)
        self.schedules[b] = (times_s.copy(), lambdas_mm.copy())
        self._write_schedule(b)

    def set_motion(self, b, motion):
        """Prescribe the jaw and hyoid motion of simulation ``b`` (with its λ schedule).

        Parameters
        ----------
        b : int
            The simulation.
        motion : tongue_ti.engine.motion.Motion or None
            The jaw angle (deg, positive = opening) and hyoid offset (mm) over time (times on
            the schedule's clock); None or a motion at rest: the bones stay at rest.
        """
        from ..kernels.layout import P_MOTION

        self.motions[b] = None if motion is None or motion.is_rest else motion
        self.state.par[b, P_MOTION] = float(motion is not None and motion.moves_tongue)
        if self.schedules[b] is not None:
            self._write_schedule(b)

    def _write_schedule(self, b):
        from .motion import kernel_schedule, write_schedule

        write_schedule(self.state, b, *kernel_schedule(*self.schedules[b], self.motions[b]))

    def set_positions(self, b, nodes_mm, velocities_mm_s=None):
        """Set the state of simulation ``b``.

        Parameters
        ----------
        b : int
            The simulation.
        nodes_mm : array_like, shape (N, 2)
            Node positions (mm).
        velocities_mm_s : array_like, shape (N, 2), optional
            Node velocities (mm/s); default at rest.
        """
        self.state.x[b] = nodes_mm
        self.state.v[b] = 0.0 if velocities_mm_s is None else velocities_mm_s
        self.state.dv[b] = 0.0

    def resize_records(self, n_records):
        """Make room for ``n_records`` records per simulation (the old records are lost when
        the room changes).

        Parameters
        ----------
        n_records : int
            Records per simulation (at least one is kept).
        """
        if self.state.rec.shape[1] != max(n_records, 1):
            self.state.allocate_records(n_records)

    # -- running ------------------------------------------------------------------------------
    def run(self, n_steps, dt_s, *, rec_every=1, chunk_steps=None, start_step=0,
            raise_on_failure=True, end_steps=None):
        """Advance all simulations by ``n_steps`` from global step ``start_step``.

        The kernel runs in chunks (``chunk_steps``) so that a diverging run stops early.  With
        ``raise_on_failure=False`` the other runs go on (a failed run stays frozen where it
        stopped) and :meth:`failures` says which failed.  After a Ctrl-C between chunks,
        ``steps_done`` says how many steps the state holds.

        Parameters
        ----------
        n_steps : int
            Steps of the longest run.
        dt_s : float
            The time step (s).
        rec_every : int
            Record the state every this many steps (and at the start).
        chunk_steps : int, optional
            Steps per kernel launch (default all in one).
        start_step : int
            The global step the run starts from (the schedules' time is ``step · dt_s``).
        raise_on_failure : bool
            Raise the first failure (True) or let the other runs go on (False).
        end_steps : array_like of int, shape (B,), optional
            Simulation b stops after ``end_steps[b]`` ≤ ``n_steps`` steps (a batch of runs of
            different lengths); it is paused there (the kernel skips it), so that neither its
            state, its failures nor its solver counts depend on the longer runs of its batch.

        Raises
        ------
        SimulationDiverged
            When a run fails and ``raise_on_failure`` is True, naming its time and node.
        ValueError
            When ``end_steps`` lies outside [0, ``n_steps``].
        """
        from ..kernels.layout import S_STEPS, ST_STEP

        s = self.state
        ends = (np.full(self.batch, n_steps, np.int64) if end_steps is None
                else np.asarray(end_steps, np.int64).reshape(self.batch))
        if ends.min(initial=0) < 0 or ends.max(initial=0) > n_steps:
            raise ValueError(f"end_steps must lie in [0, n_steps={n_steps}]")
        self._last_run = (dt_s, int(rec_every), int(start_step), ends)
        steps_before = s.stats[:, S_STEPS].copy()
        s.status[:] = 0.0
        s.reset_solver()  # the chunks of one call share their factor (chunking-independent)
        chunk = int(chunk_steps or n_steps)
        done = 0
        self.steps_done = 0  # (a Ctrl-C between chunks leaves the state of this many steps)
        try:
            if n_steps == 0 or (ends == 0).any():
                # a launch of no step records the start state (of every run: a run of no
                # step has only that record; to the others it is one more launch boundary)
                s.run(start_step, 0, dt_s, rec_every=rec_every)
                s.code[(ends == 0) & (s.code == 0)] = SETTLED
            while done < n_steps:
                # a launch ends where a run of the batch ends, so that the run pauses there
                # (the solver state carries over launches: cutting them does not change a run)
                later = ends[ends > done]
                k = int(min(chunk, n_steps - done, later.min() - done if later.size else chunk))
                s.run(start_step + done, k, dt_s, rec_every=rec_every)
                done += k
                self.steps_done = done
                s.code[(ends == done) & (s.code == 0)] = SETTLED
                if not (s.code == 0).any() or (raise_on_failure and (s.code > 0).any()):
                    break
        finally:
            paused = s.code == SETTLED
            s.code[paused] = 0
            # the kernel counts every launch's steps, also for a row it skipped: a run's steps
            # are those it did (to its end, or to the step its failure stopped: ST_STEP)
            did = np.minimum(ends, done)
            failed = s.code > 0
            did[failed] = s.status[failed, ST_STEP] - start_step
            s.stats[:, S_STEPS] = steps_before + did
        self.step_index = start_step + n_steps
        if raise_on_failure:
            self.raise_on_failure(dt_s)

    def failures(self, dt_s, labels=None) -> dict:
        """The failed simulations of the batch.

        Parameters
        ----------
        dt_s : float
            The time step of the run (for the failure's time).
        labels : list of str, optional
            A message names run b as ``labels[b]`` (default ``"simulation b"``).

        Returns
        -------
        dict
            {simulation index: :class:`SimulationDiverged`} for every failed simulation.
        """
        from ..kernels.layout import (P_TIME0, STATUS_CRUSHED, STATUS_NEWTON_DIVERGED,
                                      STATUS_NO_DESCENT, STATUS_NON_FINITE)

        s = self.state
        out = {}
        mesh = self.model.mesh
        for b in np.nonzero(s.code > 0)[0]:
            b = int(b)
            who = labels[b] if labels is not None else f"simulation {b}"
            code, step, node, value, crushed, ratio = s.status[b]
            t = s.par[b, P_TIME0] + step * dt_s
            col, row = divmod(int(node), mesh.n_rows)
            where = f"node {int(node)} (column {col}, row {row})"
            if code == STATUS_NON_FINITE:
                msg = (f"{who} diverged at t = {1e3 * t:.2f} ms: non-finite or huge state "
                       f"at {where}; try a smaller dt_s (now {dt_s:g} s)")
            elif code == STATUS_NEWTON_DIVERGED:
                msg = (f"{who} stopped at t = {1e3 * t:.2f} ms: a Newton step diverged, "
                       f"{where} moving at {value:.3g} mm/s (limit max_speed_mm_s); the muscle "
                       f"commands load the soft mesh beyond what it can carry, or dt_s "
                       f"(now {dt_s:g} s) is too large")
                if crushed > 0:
                    ecol, erow = divmod(int(crushed) - 1, mesh.n_rows - 1)
                    msg += (f"; in the same step element {int(crushed) - 1} (column {ecol}, row "
                            f"{erow}) was crushed or inverted (area ratio {ratio:.3f})")
            elif code == STATUS_NO_DESCENT:
                msg = (f"{who} stopped at t = {1e3 * t:.2f} ms: the incremental potential's "
                       f"Newton iterations find no step that lowers it, or do not converge "
                       f"within newton_iterations, even split into sub-steps of {value:.3g} s "
                       f"(dt_s {dt_s:g} s / 2^{int(np.log2(dt_s / value))})")
            elif code == STATUS_CRUSHED:
                ecol, erow = divmod(int(node), mesh.n_rows - 1)
                msg = (f"{who} failed at t = {1e3 * t:.2f} ms: element {int(node)} "
                       f"(column {ecol}, row {erow}) is crushed or inverted (area ratio "
                       f"{value:.3f}); the muscle commands deform the tongue beyond what the "
                       f"mesh can follow")
            else:
                msg = (f"{who}: palate penetration ran away at t = {1e3 * t:.2f} ms: "
                       f"{value:.3f} mm at {where} (limit max_penetration_mm); "
                       f"try a smaller dt_s (now {dt_s:g} s)")
            out[b] = SimulationDiverged(msg, reason=msg[len(who):].lstrip(": "), time_s=float(t),
                                        step=int(step) if code in (2, 5) else int(step) - 1)
        return out

    def raise_on_failure(self, dt_s):
        """Raise the :class:`SimulationDiverged` of the first failed simulation, if any.

        Parameters
        ----------
        dt_s : float
            The time step of the run.

        Raises
        ------
        SimulationDiverged
            When a simulation of the batch failed.
        """
        failed = self.failures(dt_s)
        if failed:
            raise failed[min(failed)]

    def settle(self, lambdas_mm, settings=SettleSettings(), *, extra_alpha=0.0,
               raise_on_failure=True, start_lambdas_mm=None, motions=None, **changes):
        """Hold constant λ from the current state until every node is slower than the tolerance.

        A node's speed is its mean over the last check interval (the distance it moved over
        that time): the end-of-step velocity of an implicit step carries its Newton
        tolerance's noise, up to newton_tol_mm / dt (1 mm/s at 1 ms), larger than the
        tolerance of a settle, while the posture it leaves stands still.  The command ramps
        over ``ramp_s`` from the rest λ (or ``start_lambdas_mm``).  A simulation that has
        settled is paused (the kernel skips it) while the others go on, so that its posture
        does not depend on the rest of the batch.  The settle damps with Rayleigh α =
        ``alpha_per_s`` + ``extra_alpha`` instead of the model's (None: the model's α +
        ``extra_alpha``) and integrates with backward Euler; the parameters are the model's
        again afterwards.

        Parameters
        ----------
        lambdas_mm : array_like, shape (B, 7)
            The command (mm) each simulation holds.
        settings : SettleSettings
            Time step, tolerance, longest time, ramp, check interval and α.
        extra_alpha : float
            Added to the settle's Rayleigh α (1/s).
        raise_on_failure : bool
            False: a failed simulation stops (``state.code[b] > 0``) while the others go on.
        start_lambdas_mm : array_like, shape (B, 7), optional
            Where the ramp starts (default the larger of rest λ and the target, per muscle).
        motions : list, optional
            Per simulation, the (jaw_deg, hyoid_dx_mm, hyoid_dy_mm) it settles with (or None:
            at rest), ramped with the command from rest (:meth:`set_motion`).
        **changes
            :class:`SettleSettings` fields over ``settings`` (``dt_s=1e-3, tol_mm_s=0.1``).

        Returns
        -------
        took_s : ndarray, shape (B,)
            The simulated time each simulation ran (s).
        speed_mm_s : ndarray, shape (B,)
            Its final largest node speed (mm/s).

        Raises
        ------
        SimulationDiverged
            When a simulation fails and ``raise_on_failure`` is True.
        TypeError
            When ``changes`` names no :class:`SettleSettings` field.
        """
        settings = replace(settings, **changes) if changes else settings
        dt_s, ramp_s = settings.dt_s, settings.ramp_s
        lambdas_mm = np.asarray(lambdas_mm, float).reshape(self.batch, N_MUSCLES)
        s = self.state
        # a settle needs damping, not accuracy: backward Euler whatever the model's integrator
        saved = s.settle_params(settings.alpha_per_s, extra_alpha)
        if ramp_s > 0:
            # ramp the command from λ = rest (no force at the rest shape) to the target: a
            # sudden jump of an exponential force law would tear the mesh in the first steps
            rest = self.model.muscles.rest_lambda_mm()
            for b in range(self.batch):
                start = (np.maximum(rest, lambdas_mm[b]) if start_lambdas_mm is None
                         else start_lambdas_mm[b])
                self.set_schedule(b, [0.0, ramp_s], np.array([start, lambdas_mm[b]]))
        else:
            for b in range(self.batch):
                self.set_schedule(b, [0.0], lambdas_mm[b][None])
        if motions is not None:
            from .motion import ramped

            for b, held in enumerate(motions):
                self.set_motion(b, ramped(held, ramp_s))
        n_chunk = max(1, int(round(settings.check_every_s / dt_s)))
        t = 0.0
        step = 0
        speed = np.full(self.batch, np.inf)
        took = np.zeros(self.batch)
        s.status[:] = 0.0
        s.reset_solver()
        try:
            while t < settings.max_time_s:
                before = s.x.copy()
                s.run(step, n_chunk, dt_s, rec_every=1 << 30)
                if raise_on_failure:
                    self.raise_on_failure(dt_s)
                step += n_chunk
                t = step * dt_s
                running = s.code == 0
                moved = np.linalg.norm(s.x[running] - before[running], axis=-1).max(axis=-1)
                speed[running] = moved / (n_chunk * dt_s)
                took[running] = t
                if t > ramp_s:
                    s.code[running & (speed < settings.tol_mm_s)] = SETTLED
                if np.all(s.code != 0):
                    break
        finally:
            s.code[s.code == SETTLED] = 0
            s.restore_params(saved)
        return took, speed

    # -- reading back -------------------------------------------------------------------------
    def penetration_mm(self, b):
        """The palate penetration of simulation ``b`` now, per mesh node.

        Parameters
        ----------
        b : int
            The simulation.

        Returns
        -------
        ndarray, shape (N,)
            Penetration (mm) at each node: zero off the dorsum and without a palate.
        """
        return _full_penetration(self, b)

    def result(self, b, *, sequence="", config=None, stats=None):
        """The records of simulation ``b``'s last :meth:`run` as a SimulationResult.

        The records are those of its own run: up to its end step, to its failure when it
        failed, to the steps done when a Ctrl-C stopped the run.  ``lambda_mm`` is its
        schedule (:meth:`set_schedule`) at the recorded times.

        Parameters
        ----------
        b : int
            The simulation.
        sequence : str
            The result's ``sequence`` label.
        config : dict, optional
            The result's ``config`` (the effective settings of the run).
        stats : dict, optional
            Entries of the result's ``stats`` after the solver's counts (:func:`solver_stats`).

        Returns
        -------
        SimulationResult
            Copies of the records (the simulator may run again).

        Raises
        ------
        RuntimeError
            Before any :meth:`run`.
        IndexError
            When ``b`` is not a simulation of the batch.
        """
        from .results import SimulationResult

        if self._last_run is None:
            raise RuntimeError("Simulator.result: nothing has run yet; call run() first")
        if not 0 <= b < self.batch:
            raise IndexError(f"simulation {b} is not one of the batch's {self.batch}")
        dt, rec_every, start, ends = self._last_run
        n = int(ends[b]) // rec_every + 1  # its own records
        failed = self.failures(dt)
        if b in failed:  # a failed run keeps the records before its failure
            n = min(n, max(0, failed[b].step - start) // rec_every + 1)
        done = getattr(self, "steps_done", int(ends[b]))
        if done < ends[b]:  # stopped (Ctrl-C) before its end
            n = min(n, done // rec_every + 1)
        s = self.state
        t_b = np.arange(n) * rec_every * dt
        knots, lam = self.schedules[b]
        lam_t = np.array([np.interp(t_b, knots, lam[:, k]) for k in range(N_MUSCLES)]).T
        if self.motions[b] is not None:
            from .motion import config_entry

            config = {**(config or {}), "motion": config_entry(self.motions[b], self.rig)}
        nodes = self.model.mesh.n_nodes
        pal = self.palate
        cf = _full_penetration(self, b, s.rec_cf[b, :n]) if pal else np.zeros((n, nodes))
        pen = _full_penetration(self, b, s.rec_pen[b, :n]) if pal else np.zeros_like(cf)
        return SimulationResult(
            time_s=t_b, nodes_mm=s.rec_x[b, :n].copy(), muscle_force_n=s.rec_m[b, :n].copy(),
            contact_force_n=cf, penetration_mm=pen, youngs_modulus_pa=s.rec_E[b, :n].copy(),
            lambda_mm=lam_t, tracked_nodes=self.models[b].tracked_nodes, dt_s=dt,
            sequence=sequence, palate=pal, config=dict(config or {}),
            stats={**solver_stats(s.stats[b]), **(stats or {})},
            palate_distance_mm=_palate_distance(s.rec_gap[b, :n]) if pal else None)


# -- reading the engine's state and records -----------------------------------------------
def _full_penetration(sim, b, rec=None):
    n = sim.model.mesh.n_nodes
    out = np.zeros(n) if rec is None else np.zeros((rec.shape[0], n))
    if sim.palate:
        dors = sim.state.contact.con_node
        if rec is None:
            out[dors] = sim.state.pen[b]
        else:
            out[:, dors] = rec
    return out



def solver_stats(row) -> dict:
    """The solver's counts of one simulation by name (``kernels.layout.STATS``).

    Parameters
    ----------
    row : array_like
        A row of ``BatchState.stats``.

    Returns
    -------
    dict
        The counts as ints, the residual and Φ's rise as floats.
    """
    from ..kernels.layout import STATS

    col = dict(zip(STATS, row))
    order = ("steps", "cg_iterations", "newton_iterations", "factorizations", "chord_steps",
             "unconverged_steps", "line_search_backtracks", "split_steps")
    return {**{name: int(col[name]) for name in order},
            "potential_rise_rel": float(col["potential_rise_rel"]),
            "worst_cg_residual": float(col["worst_cg_residual"])}



def _palate_distance(rec_gap):
    from ..kernels.layout import GAP_NONE_MM

    d = np.asarray(rec_gap, float).copy()
    d[d >= GAP_NONE_MM] = np.nan  # no dorsal node under the palate
    return d

