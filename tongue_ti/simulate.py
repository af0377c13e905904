"""Simulator: owns the kernel arrays of B simulations of one model and runs them.

``Simulator`` is the low-level engine (λ schedules in, recorded arrays out).  The user-facing
functions ``simulate``, ``simulate_batch`` and ``equilibrium`` build schedules from targets and
sequence strings (``tongue_ti.control``) and wrap the records in ``SimulationResult``.
"""
from __future__ import annotations

import numpy as np

from .muscles import MUSCLES, to_kernel_arrays
from .runtime import ensure_init

N_MUSCLES = len(MUSCLES)


class SimulationDiverged(RuntimeError):
    """A run whose state became non-finite or whose palate penetration ran away."""


def _kernel_params(params):
    return dict(alpha_per_s=params.rayleigh_alpha_per_s, beta_s=params.rayleigh_beta_s,
                k_floor_n_per_mm=params.floor_stiffness_n_per_mm,
                E_passive_pa=params.E_passive_pa, E_max_pa=params.E_max_pa,
                c_per_mm=params.c_per_mm, mu_s=params.mu_reflex_s,
                contact_alpha=params.contact_alpha, contact_mu=params.contact_mu,
                contact_n=params.contact_n, max_penetration_mm=params.max_penetration_mm,
                corotational=params.formulation == "corotational", cg_tol=params.cg_tol,
                max_cg=params.max_cg_iterations, newton_iterations=params.newton_iterations,
                newton_tol_mm=params.newton_tol_mm)


class Simulator:
    """B simulations of ``model`` advanced together by the fused Taichi step.

    ``models`` may give one model per simulation (same mesh and muscle layout, any parameters;
    the mesh thickness and Poisson ratio must agree since they fix the element matrices).
    """

    def __init__(self, model, batch=1, *, palate=True, n_records=1, models=None):
        ensure_init()
        from .kernels.problem import prepare_mesh
        from .kernels.state import BatchState, ContactArrays

        self.model = model
        self.models = list(models) if models is not None else [model] * batch
        if len(self.models) != batch:
            raise ValueError("models must give one model per simulation")
        p = model.params
        for m in self.models:
            if (m.params.thickness_mm, m.params.nu, m.params.density_kg_m3) != (
                    p.thickness_mm, p.nu, p.density_kg_m3) or m.mesh is not model.mesh:
                raise ValueError("all simulations of a batch must share mesh, thickness, nu and density")
        mesh = model.mesh
        self.mesh_arrays = prepare_mesh(mesh.nodes, mesh.quads, p.nu, p.thickness_mm,
                                        fixed_nodes=mesh.fixed_nodes, floor_nodes=mesh.floor_nodes,
                                        density_kg_m3=p.density_kg_m3)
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
            self.state.set_params(rows=b, **_kernel_params(m.params))
            self.state.mpar[b, :, 0] = m.rho_n()
            self.state.mpar[b, :, 1] = m.force_cap_n()
            self.state.mpar[b, :, 2] = m.params.F_sat_n
        self.state.E[:] = p.E_passive_pa
        self.batch = batch
        self.step_index = 0

    # -- set-up -------------------------------------------------------------------------------
    def set_schedule(self, b, times_s, lambdas_mm):
        """λ(t) of simulation b: piecewise linear through (times_s[k], lambdas_mm[k, :])."""
        times_s = np.asarray(times_s, float)
        lambdas_mm = np.asarray(lambdas_mm, float).reshape(len(times_s), N_MUSCLES)
        K = len(times_s)
        s = self.state
        if s.lam_t.shape[1] < K:
            s.lam_t = np.zeros((self.batch, K))
            s.lam_v = np.zeros((self.batch, K, N_MUSCLES))
        Kmax = s.lam_t.shape[1]
        s.lam_t[b, :K] = times_s
        s.lam_v[b, :K] = lambdas_mm
        s.lam_t[b, K:] = times_s[-1] + np.arange(1, Kmax - K + 1) * 1e-9
        s.lam_v[b, K:] = lambdas_mm[-1]

    def set_positions(self, b, nodes_mm, velocities_mm_s=None):
        self.state.x[b] = nodes_mm
        self.state.v[b] = 0.0 if velocities_mm_s is None else velocities_mm_s
        self.state.dv[b] = 0.0

    def resize_records(self, n_records):
        from .kernels.state import BatchState

        s = self.state
        if s.rec_x.shape[1] != max(n_records, 1):
            fresh = BatchState(s.mesh, s.muscles, s.contact, self.batch, n_records)
            for name in ("rec_x", "rec_m", "rec_cf", "rec_pen", "rec_E"):
                setattr(s, name, getattr(fresh, name))

    # -- running ------------------------------------------------------------------------------
    def run(self, n_steps, dt_s, *, rec_every=1, chunk_steps=None, start_step=0):
        """Advance all simulations by n_steps from global step ``start_step``.

        The kernel runs in chunks (``chunk_steps``) so that a diverging run stops early.
        Raises :class:`SimulationDiverged` naming the time and node when a run fails.
        """
        s = self.state
        s.status[:] = 0.0
        chunk = int(chunk_steps or n_steps)
        done = 0
        while done < n_steps:
            k = min(chunk, n_steps - done)
            s.run(start_step + done, k, dt_s, rec_every=rec_every)
            done += k
            if s.status[:, 0].any():
                break
        # record the final state when it falls on a record step
        s.run(start_step + n_steps, 0, dt_s, rec_every=rec_every)
        self.step_index = start_step + n_steps
        self.raise_on_failure(dt_s)

    def raise_on_failure(self, dt_s):
        s = self.state
        bad = np.nonzero(s.status[:, 0])[0]
        if len(bad):
            b = int(bad[0])
            code, step, node, value = s.status[b]
            t = s.par[b, 14] + step * dt_s
            mesh = self.model.mesh
            col, row = divmod(int(node), mesh.n_rows)
            where = f"node {int(node)} (column {col}, row {row})"
            if code == 1:
                msg = (f"simulation {b} diverged at t = {1e3 * t:.2f} ms: non-finite or huge state "
                       f"at {where}; try a smaller dt_s (now {dt_s:g} s)")
            elif code == 3:
                ecol, erow = divmod(int(node), mesh.n_rows - 1)
                msg = (f"simulation {b} failed at t = {1e3 * t:.2f} ms: element {int(node)} "
                       f"(column {ecol}, row {erow}) is crushed or inverted (area ratio "
                       f"{value:.3f}); the muscle commands deform the tongue beyond what the "
                       f"mesh can follow")
            else:
                msg = (f"simulation {b}: palate penetration ran away at t = {1e3 * t:.2f} ms: "
                       f"{value:.3f} mm at {where} (limit max_penetration_mm); "
                       f"try a smaller dt_s (now {dt_s:g} s)")
            raise SimulationDiverged(msg)

    def settle(self, lambdas_mm, *, dt_s=2e-3, max_time_s=3.0, tol_mm_s=1e-3, extra_alpha=0.0,
               check_every_s=0.05):
        """Hold constant λ (B, 7) from the current state until every node is slower than
        ``tol_mm_s``; returns (time used s, final max speed mm/s) per simulation."""
        lambdas_mm = np.asarray(lambdas_mm, float).reshape(self.batch, N_MUSCLES)
        s = self.state
        saved_alpha = s.par[:, 0].copy()
        s.par[:, 0] += extra_alpha
        saved_t0 = s.par[:, 14].copy()
        s.par[:, 14] = 0.0
        for b in range(self.batch):
            self.set_schedule(b, [0.0], lambdas_mm[b][None])
        n_chunk = max(1, int(round(check_every_s / dt_s)))
        t = 0.0
        step = 0
        speed = np.full(self.batch, np.inf)
        try:
            while t < max_time_s:
                s.status[:] = 0.0
                s.run(step, n_chunk, dt_s, rec_every=1 << 30)
                self.raise_on_failure(dt_s)
                step += n_chunk
                t += n_chunk * dt_s
                speed = np.abs(s.v).max(axis=(1, 2))
                if np.all(speed < tol_mm_s):
                    break
        finally:
            s.par[:, 0] = saved_alpha
            s.par[:, 14] = saved_t0
        return t, speed

    def muscle_forces_now(self):
        return self.state.mforce.copy()
