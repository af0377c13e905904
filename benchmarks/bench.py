"""Benchmarks of tongue_ti on this machine, and the same passive problem solved with SciPy.

Run ``make bench`` (or ``.venv/bin/python benchmarks/bench.py [--quick] [--arch cpu|gpu]``).
It times, in one process, after a warm-up, the median of several runs:

(a) one [aka] with the full model, ``tongue_ti.simulate("aka")`` (460 ms simulated, 920 steps of
    0.5 ms).  ``simulate`` starts from the settled [a] posture, which is cached in the process
    after the warm-up call, so the timed runs are the VCV run itself (no settling);
(b) a batch of 64 target variants of [aka] (the k_back λ of GGp and STY raised by 0–2 mm on
    a grid) through ``tongue_ti.simulate_batch``: throughput per simulation against (a);
(c) the passive linear-elastic tongue under gravity, and under the same body force upwards
    (which leaves the one-sided floor almost unloaded, so the matrix stays constant), with the
    same mesh, supports, dt and 920 steps, solved by backward Euler with SciPy (sparse assembly vectorised with NumPy; CG with a
    Jacobi preconditioner, ``splu`` refactorised every step, ``splu`` factored once) and by the
    tongue_ti kernel (``formulation="linear"``, no muscle firing, no palate), with the
    trajectories compared;
(d) the first call in a fresh process, with an empty and with a warm Taichi offline cache.

Everything is written to ``benchmarks/results.json``.  The SciPy baseline functions
(:func:`passive_problem`, :func:`scipy_backward_euler`, :func:`tongue_ti_passive`) are imported
by ``tests/test_bench.py``.

Units are tongue_ti's internal ones: N, mm, s (so E in N/mm² and masses in N·s²/mm).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "on")

import numpy as np
import scipy
import scipy.sparse as sp
import scipy.sparse.linalg as spla

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:  # run as a script from anywhere
    sys.path.insert(0, str(ROOT))

import tongue_ti  # noqa: E402

GRAVITY_MM_S2 = 9810.0
PA_TO_N_PER_MM2 = 1.0e-6
KG_PER_MM3_TO_NS2_PER_MM4 = 1.0e-9 * 1.0e-3  # kg/m³ → kg/mm³ (1e-9), kg → N·s²/mm (1e-3)
SILENT_LAMBDA_FACTOR = 10.0  # λ = 10 × rest: no fibre ever gets active
CORNERS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


# ============================================================================================
# The SciPy baseline: the passive problem as a careful NumPy/SciPy user would write it
# ============================================================================================
def _shape_gradients(xy, xi, eta):
    """Vectorised Q4 shape-function gradients at (ξ, η) for every element: xy (E, 4, 2) →
    (dN/dx (E, 4, 2), detJ (E,))."""
    dN_dxi = 0.25 * np.stack([CORNERS[:, 0] * (1.0 + CORNERS[:, 1] * eta),
                              CORNERS[:, 1] * (1.0 + CORNERS[:, 0] * xi)], axis=1)  # (4, 2)
    J = np.einsum("eik,il->ekl", xy, dN_dxi)  # J[e, k, l] = ∂x_k/∂ξ_l
    detJ = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    invJ = np.stack([np.stack([J[:, 1, 1], -J[:, 0, 1]], -1),
                     np.stack([-J[:, 1, 0], J[:, 0, 0]], -1)], 1) / detJ[:, None, None]
    return np.einsum("il,elk->eik", dN_dxi, invJ), detJ


def _b_matrices(dN):
    """Voigt B (E, 3, 8), interleaved DOFs, engineering shear."""
    B = np.zeros((len(dN), 3, 8))
    B[:, 0, 0::2] = dN[:, :, 0]
    B[:, 1, 1::2] = dN[:, :, 1]
    B[:, 2, 0::2] = dN[:, :, 1]
    B[:, 2, 1::2] = dN[:, :, 0]
    return B


def element_stiffness_batch(nodes_mm, quads, E_pa, nu, thickness_mm):
    """(E, 8, 8) plane-strain selective-reduced Q4 stiffness (N/mm) of every element at once:
    shear part with 2×2 Gauss points, volumetric part at the centre point (the element of
    :func:`tongue_ti.model.fem.element_stiffness`, vectorised over elements)."""
    xy = np.asarray(nodes_mm, float)[np.asarray(quads)]
    E = np.broadcast_to(np.asarray(E_pa, float), (len(xy),)) * PA_TO_N_PER_MM2
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = E / (2.0 * (1.0 + nu))
    D_mu = np.diag([2.0, 2.0, 1.0])
    D_lam = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    K = np.zeros((len(xy), 8, 8))
    for xi, eta in CORNERS / np.sqrt(3.0):
        dN, detJ = _shape_gradients(xy, xi, eta)
        B = _b_matrices(dN)
        K += (thickness_mm * detJ * mu)[:, None, None] * np.einsum("eki,kl,elj->eij", B, D_mu, B)
    dN, detJ = _shape_gradients(xy, 0.0, 0.0)
    B = _b_matrices(dN)
    K += (thickness_mm * 4.0 * detJ * lam)[:, None, None] * np.einsum("eki,kl,elj->eij", B, D_lam, B)
    return 0.5 * (K + K.transpose(0, 2, 1))  # exactly symmetric (a CSR is then its own CSC)


def lumped_mass(nodes_mm, quads, width_mm, density_kg_m3):
    """(N,) lumped nodal mass in N·s²/mm: each quad's mass (shoelace area × width × density)
    split over its corners."""
    xy = np.asarray(nodes_mm, float)[np.asarray(quads)]
    x, y = xy[..., 0], xy[..., 1]
    area = 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)
    m_el = area * width_mm * density_kg_m3 * KG_PER_MM3_TO_NS2_PER_MM4
    mass = np.zeros(len(nodes_mm))
    np.add.at(mass, np.asarray(quads).ravel(), np.repeat(m_el / 4.0, 4))
    return mass


@dataclass
class PassiveProblem:
    """The passive tongue on the free DOFs: rest nodes X (N, 2), stiffness K (2N × 2N CSR,
    N/mm), lumped mass (N,), external load (N, 2) N, free-DOF mask (2N,), floor nodes with
    their rest y, Rayleigh α (1/s) and β (s), floor penalty (N/mm)."""

    X: np.ndarray
    quads: np.ndarray
    Ke: np.ndarray
    K: sp.csr_matrix
    mass: np.ndarray
    f_ext: np.ndarray
    free: np.ndarray
    fixed_nodes: np.ndarray
    floor_nodes: np.ndarray
    alpha: float
    beta: float
    k_floor: float
    assembly_s: float = 0.0
    rows: np.ndarray = field(default=None, repr=False)  # global row / column of every entry
    cols: np.ndarray = field(default=None, repr=False)  # of Ke.ravel()

    @property
    def n_nodes(self):
        return len(self.X)


def _scatter_index(A, rows, cols):
    """Position in A.data (CSR, sorted indices) of each (row, col) entry of the pattern."""
    keys = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr)) * A.shape[1] + A.indices
    return np.searchsorted(keys, rows * A.shape[1] + cols)


def passive_problem(model=None, load="gravity") -> PassiveProblem:
    """Assemble the passive linear problem of ``model`` (default: the default tongue):
    K from the vectorised element, lumped mass, ``load`` = ``"gravity"`` (−9.81 m/s² in y) or a
    (N, 2) array of nodal forces in N."""
    model = model or tongue_ti.TongueModel.default()
    p, mesh = passive_model(model).params, model.mesh  # the passive step's mass (its inertia width)
    t0 = time.perf_counter()
    X = np.asarray(mesh.nodes, float)
    quads = np.asarray(mesh.quads, np.int64)
    n = len(X)
    Ke = element_stiffness_batch(X, quads, p.E_passive_pa, p.nu, p.thickness_mm)
    dofs = np.stack([2 * quads, 2 * quads + 1], axis=2).reshape(len(quads), 8)
    rows = np.repeat(dofs, 8, axis=1).ravel()
    cols = np.tile(dofs, (1, 8)).ravel()
    K = sp.csr_matrix((Ke.ravel(), (rows, cols)), shape=(2 * n, 2 * n))  # sums duplicates
    K.sort_indices()
    # the inertia's width (ModelParams.inertia_width_mm since issue 15; the thickness before)
    mass = lumped_mass(X, quads, getattr(p, "inertia_width_mm", p.thickness_mm), p.density_kg_m3)
    if isinstance(load, str):
        if load != "gravity":
            raise ValueError(f"load={load!r}: 'gravity' or an (N, 2) array")
        f_ext = np.zeros((n, 2))
        f_ext[:, 1] = -GRAVITY_MM_S2 * mass
    else:
        f_ext = np.asarray(load, float).reshape(n, 2)
    free = np.ones((n, 2), bool)
    free[np.asarray(mesh.fixed_nodes)] = False
    return PassiveProblem(X=X, quads=quads, Ke=Ke, K=K, mass=mass, f_ext=f_ext,
                          free=free.ravel(), fixed_nodes=np.asarray(mesh.fixed_nodes),
                          floor_nodes=np.asarray(mesh.floor_nodes), alpha=p.rayleigh_alpha_per_s,
                          beta=p.rayleigh_beta_s, k_floor=p.floor_stiffness_n_per_mm,
                          assembly_s=time.perf_counter() - t0, rows=rows, cols=cols)


def scipy_backward_euler(prob: PassiveProblem, n_steps, dt_s, solver="splu_once", *,
                         cg_rtol=1e-6, record=True):
    """Backward Euler from rest, the linearly implicit step of tongue_ti written with SciPy:

        (M + dt·C + dt²·K) Δv = dt·f(x + dt·v, v),  v ← v + Δv,  x ← x + dt·v

    on the free DOFs, with f = f_ext − K u − C v − f_floor, C = αM + βK, and the one-sided
    mouth-floor penalty (k_floor on the y DOF of each floor node below its rest height at the
    predictor x + dt·v, as tongue_ti does; it adds dt²·k_floor to the matrix diagonal).

    ``solver``: ``"cg"`` (scipy.sparse.linalg.cg, Jacobi preconditioner, warm start from the
    previous Δv, stopping at ‖r‖ ≤ cg_rtol·‖b‖ like tongue_ti), ``"splu"`` (re-assemble the
    matrix from the element matrices and refactorise it every step, as a changing tangent —
    corotation, activation stiffening — would need) or ``"splu_once"`` (factor once and reuse;
    refactorised only if the set of floor nodes in contact changes).

    Returns (trajectory (n_steps + 1, N, 2) mm or the final nodes, info dict).
    """
    if solver not in ("cg", "splu", "splu_once"):
        raise ValueError(f"solver={solver!r}: 'cg', 'splu' or 'splu_once'")
    n = prob.n_nodes
    fr = np.nonzero(prob.free)[0]
    Kf = prob.K[fr][:, fr].tocsr()
    Kf.sort_indices()
    mf = np.repeat(prob.mass, 2)[fr]
    fext = prob.f_ext.ravel()[fr]
    c_m, c_k = 1.0 + dt_s * prob.alpha, dt_s * prob.beta + dt_s ** 2
    A_base = (sp.diags(c_m * mf) + c_k * Kf).tocsr()
    A_base.sort_indices()
    # floor: y DOF of each floor node, its position among the free DOFs and its rest height
    floor_dof = 2 * prob.floor_nodes + 1
    pos = np.full(2 * n, -1)
    pos[fr] = np.arange(len(fr))
    floor_pos = pos[floor_dof]
    keep = floor_pos >= 0
    floor_pos, floor_y = floor_pos[keep], prob.X.ravel()[floor_dof[keep]]
    diag_idx = _scatter_index(A_base, np.arange(len(fr)), np.arange(len(fr)))
    a_floor = dt_s ** 2 * prob.k_floor
    # re-assembly straight into A's CSR data: the element entries on free rows and columns
    on_free = (pos[prob.rows] >= 0) & (pos[prob.cols] >= 0)
    scatter = _scatter_index(A_base, pos[prob.rows[on_free]], pos[prob.cols[on_free]])

    def system(active, data=None):
        A = A_base.copy() if data is None else sp.csr_matrix(
            (data, A_base.indices, A_base.indptr), shape=A_base.shape)
        A.data[diag_idx[floor_pos[active]]] += a_floor
        return A

    X = prob.X.ravel()[fr]
    u = np.zeros(len(fr))
    v = np.zeros(len(fr))
    dv = np.zeros(len(fr))
    traj = np.empty((n_steps + 1, n, 2)) if record else None
    full = prob.X.ravel().copy()
    if record:
        traj[0] = prob.X
    info = dict(solver=solver, n_dofs=len(fr), nnz=int(A_base.nnz), cg_iterations=0,
                factorizations=0, max_cg_residual=0.0, floor_contact_changes=0)
    last_active = None
    lu_cache: dict = {}
    it_count = [0]

    def count(_):
        it_count[0] += 1

    t0 = time.perf_counter()
    for step in range(n_steps):
        u_pred = u + dt_s * v
        active = X[floor_pos] + u_pred[floor_pos] < floor_y
        if last_active is not None and np.any(active != last_active):
            info["floor_contact_changes"] += 1
        last_active = active
        f = fext - Kf @ (u_pred + prob.beta * v) - prob.alpha * mf * v
        f[floor_pos[active]] += prob.k_floor * (floor_y[active] - X[floor_pos[active]]
                                                - u_pred[floor_pos[active]])
        rhs = dt_s * f
        if solver == "cg":
            A = system(active)
            Minv = sp.diags(1.0 / A.diagonal())
            it_count[0] = 0
            dv, status = spla.cg(A, rhs, x0=dv, rtol=cg_rtol, atol=0.0, maxiter=5000, M=Minv,
                                 callback=count)
            if status != 0:
                raise RuntimeError(f"scipy cg did not converge (status {status})")
            info["cg_iterations"] += it_count[0]
            nb = np.linalg.norm(rhs)
            if nb > 0:
                info["max_cg_residual"] = max(info["max_cg_residual"],
                                              float(np.linalg.norm(rhs - A @ dv) / nb))
        elif solver == "splu":
            # a changing tangent: element matrices (here the same ones: E stays E_passive)
            # assembled into the CSR data of the fixed pattern, then a new factorisation
            data = np.bincount(scatter, weights=c_k * prob.Ke.ravel()[on_free],
                               minlength=A_base.nnz)
            data[diag_idx] += c_m * mf
            A = system(active, data)  # symmetric: its CSR arrays are its CSC arrays
            lu = spla.splu(sp.csc_matrix((A.data, A.indices, A.indptr), shape=A.shape))
            info["factorizations"] += 1
            dv = lu.solve(rhs)
        else:
            key = active.tobytes()
            lu = lu_cache.get(key)
            if lu is None:
                A = system(active)
                lu = lu_cache[key] = spla.splu(sp.csc_matrix((A.data, A.indices, A.indptr),
                                                             shape=A.shape))
                info["factorizations"] += 1
            dv = lu.solve(rhs)
        v = v + dv
        u = u + dt_s * v
        if record:
            full[fr] = X + u
            traj[step + 1] = full.reshape(n, 2)
    info["solve_s"] = time.perf_counter() - t0
    info["steps"] = n_steps
    if not record:
        full[fr] = X + u
        return full.reshape(n, 2), info
    return traj, info


def passive_model(model=None, *, newton_iterations=1, **changes):
    """``model`` (default tongue) with ``formulation="linear"``; ``newton_iterations=1`` makes
    tongue_ti's step the linearly implicit backward Euler step that SciPy solves (the integrator
    is set to backward Euler and the time step to the plain Newton iteration for that: the
    incremental potential's line search has nothing to add on a linear problem); other keywords
    are further :class:`~tongue_ti.ModelParams` fields (e.g. ``cg_tol``)."""
    model = model or tongue_ti.TongueModel.default()
    extra = {"step_solver": "newton"} if has_param("step_solver") else {}
    if has_param("inertia_width_mm"):
        # the slice's own mass, as before issue 15: a whole tongue's 100 g under gravity
        # crushes the linear (small-strain) passive slice within 40 ms, and the comparison
        # with SciPy is about the step, not the tongue
        extra["inertia_width_mm"] = model.params.thickness_mm
    return model.with_params(formulation="linear", newton_iterations=newton_iterations,
                             **{"integrator": "backward_euler", **extra, **changes})


def has_param(name):
    return name in tongue_ti.ModelParams.__dataclass_fields__


def tongue_ti_passive(prob: PassiveProblem, model, n_steps, dt_s, *, record=True):
    """The same passive problem in tongue_ti's kernel: ``Simulator(model, palate=False)``, every
    λ at 10 × rest (no muscle fires, so E stays E_passive), the SciPy load in ``state.f_ext``,
    starting at rest.  Returns (trajectory (n_steps + 1, N, 2) mm, info dict)."""
    from tongue_ti.engine.simulate import Simulator

    n_rec = n_steps + 1 if record else 1
    sim = Simulator(model, batch=1, palate=False, n_records=n_rec)
    silent = SILENT_LAMBDA_FACTOR * np.asarray(model.muscles.rest_lambda_mm(), float)
    sim.set_schedule(0, [0.0], silent[None])
    sim.set_positions(0, np.asarray(model.mesh.nodes, float))
    sim.state.f_ext[0] = prob.f_ext
    t0 = time.perf_counter()
    sim.run(n_steps, dt_s, rec_every=1 if record else 1 << 30)
    wall = time.perf_counter() - t0
    st = sim.state.stats[0]
    info = dict(solve_s=wall, steps=int(st[0]), cg_iterations=int(st[1]),
                newton_iterations=int(st[4]), max_cg_residual=float(st[2]),
                factorizations=int(st[5]) if len(st) > 5 else None,
                max_muscle_force_n=float(np.abs(sim.state.mforce).max()),
                mass_rel_diff=float(np.max(np.abs(sim.mesh_arrays.mass - prob.mass) / prob.mass)))
    traj = sim.state.rec_x[0].copy() if record else sim.state.x[0].copy()
    return traj, info


# ============================================================================================
# Benchmark driver
# ============================================================================================
def load_average():
    """The 1-, 5- and 15-minute load averages now (os.getloadavg), or None where there are none."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def git_commit(root=ROOT):
    """(the full commit hash of ``git rev-parse HEAD``, whether tongue_ti/ differs from it) of
    the checkout at ``root``; (None, None) outside a git checkout."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                              text=True)
        if head.returncode != 0:
            return None, None
        dirty = subprocess.run(["git", "status", "--porcelain", "tongue_ti"], cwd=root,
                               capture_output=True, text=True).stdout.strip()
    except OSError:
        return None, None
    return head.stdout.strip(), bool(dirty)


def cpu_model():
    """The CPU's model name (/proc/cpuinfo, else platform.processor()), or "unknown"."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_info(arch):
    """The machine (CPU model, cores), the code (commit, versions) and the load at the start."""
    import hashlib

    import taichi as ti

    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = os.cpu_count()
    commit, dirty = git_commit()  # which code was timed: the commit, whether tongue_ti/ differs
    src = hashlib.sha1(b"".join(f.read_bytes() for f in sorted((ROOT / "tongue_ti").rglob("*.py"))))
    return dict(commit=commit, git_head=commit[:7] if commit else None, tongue_ti_modified=dirty,
                tongue_ti_source_sha1=src.hexdigest()[:12],
                platform=platform.platform(), python=platform.python_version(), cpu=cpu_model(),
                cores=os.cpu_count(), cores_usable=affinity, load_average=load_average(),
                taichi=".".join(map(str, ti.__version__)), numpy=np.__version__,
                scipy=scipy.__version__, tongue_ti=tongue_ti.__version__, arch=arch)


class Section:
    """One part of the benchmark, from its construction to :meth:`end`: records in
    ``results["sections"][name]`` when it started (local ISO time), how long it took and the
    load averages at its start and end."""

    def __init__(self, results, name):
        import datetime

        self.t0 = time.perf_counter()
        self.entry = results.setdefault("sections", {}).setdefault(name, {})
        self.entry.update(started=datetime.datetime.now().isoformat(timespec="seconds"),
                          load_start=load_average())

    def end(self):
        self.entry.update(seconds=time.perf_counter() - self.t0, load_end=load_average())
        return self.entry


# the headline figures: (key, section, what, unit, value from the results)
FIGURES = (
    ("single_aka_s", "single", "(a) one [aka], full model, from the cached [a] equilibrium",
     "s wall", lambda r: r["single"]["wall_s"]),
    ("batch_per_simulation_s", "batch", "(b) per simulation in a batch of target variants",
     "s wall", lambda r: r["batch"]["per_simulation_s"]),
    ("batch_throughput_vs_one_by_one", "batch", "(b) batch throughput / the same runs one by one",
     "ratio", lambda r: r["batch"]["throughput_vs_one_by_one"]),
    ("passive_gravity_scipy_splu_vs_tongue_ti", "passive",
     "(c) passive, gravity: SciPy splu every step ms/step / tongue_ti's", "ratio",
     lambda r: r["passive"]["gravity"]["runs"]["scipy_splu_each_step"]["ms_per_step"]
     / r["passive"]["gravity"]["runs"]["tongue_ti"]["ms_per_step"]),
    ("first_call_cold_s", "first_call", "(d) fresh process, empty caches: import + simulate",
     "s wall", lambda r: r["first_call"]["cold"]["total_s"]),
    ("first_call_warm_s", "first_call", "(d) fresh process, warm caches: import + simulate",
     "s wall", lambda r: r["first_call"]["warm"]["total_s"]),
)


def figures(res):
    """{key: figure} of the headline numbers of a results dict, each with where it comes from:
    the value and its unit, the CPU and cores, the commit, when it ran and the 1-minute load
    average at the start and end of its part (None where the results predate that record).
    Parts that did not run (``--no-first-call``) give no figure."""
    mi, sections = res["machine"], res.get("sections", {})
    out = {}
    for key, section, what, unit, value in FIGURES:
        try:
            v = float(value(res))
        except (KeyError, TypeError, ZeroDivisionError):
            continue
        sec = sections.get(section, {})
        first = (lambda la: la[0] if la else None)
        out[key] = dict(figure=what, value=v, unit=unit, cpu=mi.get("cpu"), cores=mi.get("cores"),
                        cores_usable=mi.get("cores_usable"),
                        commit=mi.get("commit") or mi.get("git_head"),
                        tongue_ti_modified=mi.get("tongue_ti_modified"),
                        measured=sec.get("started"),
                        load_start=first(sec.get("load_start") or
                                         (mi.get("load_average") if section == "single" else None)),
                        load_end=first(sec.get("load_end")))
    return out


def provenance_line(res):
    """Where the figures come from, in one sentence (README's performance paragraph)."""
    mi = res["machine"]
    loads = [f.get(k) for f in figures(res).values() for k in ("load_start", "load_end")]
    loads = [x for x in loads if x is not None]
    commit = (mi.get("commit") or mi.get("git_head") or "unknown")[:7]
    when = res.get("sections", {}).get("single", {}).get("started", "")[:10]
    load = (f"1-minute load {min(loads):.2f}–{max(loads):.2f}" if len(loads) > 1 else
            f"1-minute load {loads[0]:.2f} at the start" if loads else "load not recorded")
    return (f"`make bench` on {mi.get('cpu')}, {mi.get('cores')} cores ({mi.get('cores_usable')} usable), "
            f"commit {commit}{' with tongue_ti/ modified' if mi.get('tongue_ti_modified') else ''}"
            f"{', ' + when if when else ''}, {load} (benchmarks/results.json)")


def timed(fn, repeats):
    """(median wall s, all walls, last result) of ``repeats`` calls."""
    walls, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), walls, out


def _grid_shape(n):
    a = max(d for d in range(1, int(np.sqrt(n)) + 1) if n % d == 0)
    return a, n // a


def batch_specs(n, sequence="aka", shift_mm=2.0):
    """n variants of the default k_back target: the GGp and STY λ raised by 0 … shift_mm on an
    a × b grid (a·b = n).  Raised, not lowered: lowering the STY λ of the default k_back by
    1 mm (or GGp's by 2 mm) already crushes an element near t = 200 ms, and one failed
    simulation stops the whole batch."""
    from tongue_ti.model.control import load_targets
    from tongue_ti.model.muscles import MUSCLES

    base = load_targets()["k_back"]
    na, nb = _grid_shape(n)
    i_ggp, i_sty = MUSCLES.index("GGp"), MUSCLES.index("STY")
    specs, shifts = [], []
    for dg in (np.linspace(0.0, shift_mm, na) if na > 1 else [0.0]):
        for ds in (np.linspace(0.0, shift_mm, nb) if nb > 1 else [0.0]):
            lam = base.copy()
            lam[i_ggp] += dg
            lam[i_sty] += ds
            specs.append(dict(sequence=sequence, targets={"k_back": lam}))
            shifts.append((float(dg), float(ds)))
    return specs, shifts


FIRST_CALL = ("import json, time; t = time.time(); import tongue_ti; t_imp = time.time() - t; "
              "{init}r = tongue_ti.simulate('aka'); "
              "print(json.dumps(dict(total_s=time.time() - t, import_s=t_imp, steps=r.stats['steps'])))")


def first_call(arch, cache_home):
    env = dict(os.environ, XDG_CACHE_HOME=str(cache_home), ENABLE_TAICHI_HEADER_PRINT="0",
               TI_SKIP_VERSION_CHECK="on")
    init = "" if arch == "cpu" else f"tongue_ti.init(arch={arch!r}); "
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", FIRST_CALL.format(init=init)], env=env, cwd=str(ROOT),
                         capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(f"first-call subprocess failed:\n{out.stderr[-2000:]}")
    res = json.loads(out.stdout.strip().splitlines()[-1])
    res["process_wall_s"] = wall
    return res


def first_calls(arch, n_cold, n_warm):
    """(d): ``n_cold`` fresh processes each with an empty cache folder, then ``n_warm`` more in
    the last one's folder (its kernels and [a] equilibrium cached).  Returns (cold, warm): each
    the median of its runs' times (``total_s``: import + the first simulate, inside the
    process; ``import_s``; ``process_wall_s``: the whole process from outside) and ``runs``,
    every run's own."""
    def median_of(runs):
        out = {k: statistics.median(r[k] for r in runs)
               for k in ("total_s", "import_s", "process_wall_s")}
        out.update(steps=runs[-1]["steps"], runs=runs)
        return out

    colds, warms = [], []
    for i in range(n_cold):
        with tempfile.TemporaryDirectory(prefix="tongue_ti_bench_cache_") as tmp:
            colds.append(first_call(arch, tmp))
            if i == n_cold - 1:
                warms = [first_call(arch, tmp) for _ in range(n_warm)]
    return median_of(colds), median_of(warms)


def passive_case(prob, model, n_steps, dt, repeats, log, label):
    """(c) for one load: every tongue_ti and SciPy variant, warm-up + ``repeats`` timed runs,
    trajectories compared with SciPy's splu-once."""
    out = dict(load=label, steps=n_steps, dt_s=dt, assembly_s=prob.assembly_s,
               n_dofs=int(prob.free.sum()))
    runs = {}
    m1 = passive_model(model, newton_iterations=1)
    m3 = passive_model(model, newton_iterations=model.params.newton_iterations)
    variants = [("tongue_ti", lambda: tongue_ti_passive(prob, m1, n_steps, dt)),
                ("tongue_ti_newton", lambda: tongue_ti_passive(prob, m3, n_steps, dt))]
    if has_param("preconditioner") and model.params.preconditioner != "jacobi":
        mj = passive_model(model, newton_iterations=1, preconditioner="jacobi")
        variants.append(("tongue_ti_jacobi", lambda: tongue_ti_passive(prob, mj, n_steps, dt)))
    variants += [
        # the tolerance of tongue_ti's single solve per step (newton_iterations=1 solves its
        # last, here only, iteration to min(cg_tol, 1e-6)): the same accuracy
        ("scipy_cg", lambda: scipy_backward_euler(prob, n_steps, dt, "cg",
                                                  cg_rtol=min(model.params.cg_tol, 1e-6))),
        ("scipy_splu_each_step", lambda: scipy_backward_euler(prob, n_steps, dt, "splu")),
        ("scipy_splu_once", lambda: scipy_backward_euler(prob, n_steps, dt, "splu_once"))]
    log(f"  {label}", flush=True)
    for name, fn in variants:
        fn()  # warm-up
        walls, solves = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            traj, info = fn()
            walls.append(time.perf_counter() - t0)
            solves.append(info["solve_s"])
        runs[name] = dict(wall_s=statistics.median(walls), walls_s=walls,
                          solve_s=statistics.median(solves), solves_s=solves,
                          ms_per_step=1e3 * statistics.median(solves) / n_steps, info=info,
                          traj=traj)
        log(f"    {name}: {runs[name]['solve_s']:.3f} s stepping, {runs[name]['wall_s']:.3f} s "
            "with set-up", flush=True)
    ref = runs["scipy_splu_once"]["traj"]
    for name, run in runs.items():
        run["max_node_diff_vs_splu_once_mm"] = float(np.abs(run["traj"] - ref).max())
        run["max_displacement_mm"] = float(np.abs(run["traj"] - prob.X[None]).max())
        run["final_max_displacement_mm"] = float(np.abs(run["traj"][-1] - prob.X).max())
        del run["traj"]
    out["runs"] = runs
    return out


def run_benchmark(args):
    quick = args.quick
    rep_single = args.repeats or (2 if quick else 15)  # 0.13 s each: enough for a stable median
    n_batch = args.batch or (8 if quick else 64)
    rep_batch = args.batch_repeats or (1 if quick else 2)
    rep_passive = args.repeats or (2 if quick else 5)
    tongue_ti.init(arch=args.arch)
    results = dict(machine=machine_info(args.arch), options=vars(args))
    model = tongue_ti.TongueModel.default()
    results["machine"]["preconditioner"] = getattr(model.params, "preconditioner", "jacobi")
    results["model_params"] = {k: getattr(model.params, k) for k in model.params.__dataclass_fields__}
    dt = model.params.dt_s
    log = print if not args.silent else (lambda *a, **k: None)

    # ---- (a) one [aka] -----------------------------------------------------------------
    part = Section(results, "single")
    log(f"(a) warm-up simulate('aka') (compiles / loads kernels, settles the [a] equilibrium) ...",
        flush=True)
    t0 = time.perf_counter()
    r = tongue_ti.simulate("aka")
    warm = time.perf_counter() - t0
    n_steps = r.stats["steps"]
    sim_time = n_steps * dt
    log(f"    {warm:.2f} s; timing {rep_single} runs ...", flush=True)
    med, walls, r = timed(lambda: tongue_ti.simulate("aka"), rep_single)
    results["single"] = dict(warmup_s=warm, wall_s=med, walls_s=walls, steps=n_steps,
                             simulated_s=sim_time, cg_iterations=r.stats["cg_iterations"],
                             newton_iterations=r.stats["newton_iterations"],
                             factorizations=r.stats.get("factorizations"),
                             note="from the cached [a] equilibrium: times the VCV run itself")
    part.end()

    # ---- (b) batch of target variants ------------------------------------------------------
    part = Section(results, "batch")
    shift = args.shift_mm
    while True:
        specs, shifts = batch_specs(n_batch, shift_mm=shift)
        log(f"(b) simulate_batch of {n_batch} k_back variants (GGp, STY λ + 0…{shift:g} mm), "
            f"{rep_batch} run(s) ...", flush=True)
        try:
            med_b, walls_b, rb = timed(lambda: tongue_ti.simulate_batch(specs), rep_batch)
            break
        except tongue_ti.SimulationDiverged as exc:
            # one failed simulation stops the whole batch: retry on a narrower grid
            log(f"    a variant failed ({exc}); retrying with + 0…{shift / 2:g} mm", flush=True)
            results.setdefault("batch_failures", []).append(dict(shift_mm=shift, error=str(exc)))
            shift /= 2
            if shift < 0.1:
                raise
    # the same variants one at a time: the fair single-run throughput (the variants need more
    # CG iterations than the default [aka] of (a))
    log(f"    the same {n_batch} variants one by one ...", flush=True)
    t0 = time.perf_counter()
    for spec in specs:
        tongue_ti.simulate(**spec)
    one_by_one = time.perf_counter() - t0
    cg_b = [x.stats["cg_iterations"] for x in rb]
    st_b = [x.stats["steps"] for x in rb]
    nw_b = [x.stats["newton_iterations"] for x in rb]
    results["batch"] = dict(n=n_batch, shift_mm=shift, wall_s=med_b, walls_s=walls_b,
                            shifts_mm_ggp_sty=shifts,
                            steps=st_b, cg_iterations=cg_b, newton_iterations=nw_b,
                            per_simulation_s=med_b / n_batch,
                            throughput_vs_single=med / (med_b / n_batch),
                            one_by_one_s=one_by_one,
                            throughput_vs_one_by_one=one_by_one / med_b,
                            closure_s=[x.closure_s for x in rb])
    part.end()

    # ---- (c) passive linear problem: tongue_ti vs SciPy ---------------------------------------
    part = Section(results, "passive")
    log("(c) passive linear tongue: SciPy vs tongue_ti, gravity and the same force upwards ...",
        flush=True)
    prob = passive_problem(model)
    lift = prob.f_ext.copy()
    lift[:, 1] *= -1.0
    results["passive"] = {
        "gravity": passive_case(prob, model, n_steps, dt, rep_passive, log,
                                "gravity: -9810 mm/s² body force in y, from rest"),
        "lift": passive_case(passive_problem(model, load=lift), model, n_steps, dt, rep_passive,
                             log, "lift: +9810 mm/s² body force in y (the floor stays almost "
                                  "unloaded), from rest")}
    part.end()

    # ---- (d) first call ---------------------------------------------------------------------
    if not args.no_first_call:
        part = Section(results, "first_call")
        log("(d) first call in a fresh process: empty, then warm Taichi offline cache ...", flush=True)
        cold, warm_c = first_calls(args.arch, 1 if quick else 3, 1 if quick else 5)
        results["first_call"] = dict(cold=cold, warm=warm_c,
                                     note="cold: compiles the kernels and settles the [a] "
                                          "equilibrium; warm: loads both from the caches; "
                                          "medians of fresh processes")
        part.end()
    return results


def format_table(res):
    single = res["single"]
    n_steps = single["steps"]
    sim_s = single["simulated_s"]
    lines = []
    mi = res["machine"]
    lines.append(f"machine: {mi['platform']} | CPU {mi['cpu']} | {mi['cores']} cores "
                 f"({mi['cores_usable']} usable) | load avg {', '.join(f'{x:.2f}' for x in mi['load_average'] or [])}")
    lines.append(f"         Python {mi['python']}, Taichi {mi['taichi']} (arch={mi['arch']}), "
                 f"NumPy {mi['numpy']}, SciPy {mi['scipy']}, tongue_ti {mi['tongue_ti']}")
    lines.append(f"         commit {mi.get('commit') or mi.get('git_head')}"
                 f"{' (tongue_ti/ modified)' if mi.get('tongue_ti_modified') else ''}; 1-minute load "
                 "per part (start → end): " + ", ".join(
                     f"{name} {sec['load_start'][0]:.2f} → {sec['load_end'][0]:.2f}"
                     for name, sec in res.get("sections", {}).items()
                     if sec.get("load_start") and sec.get("load_end")))
    hdr = f"{'case':<58} {'wall s':>9} {'s/sim s':>8} {'ms/step':>8} {'CG/step':>8} {'ratio':>7} {'max|dx| mm':>11}"
    lines.append(hdr)
    lines.append("-" * len(hdr))

    def row(name, wall, steps, simulated, cg=None, ratio=None, diff=None, stepping_s=None):
        """stepping_s: the time of the stepping loop alone (default: wall)."""
        stepping_s = wall if stepping_s is None else stepping_s
        cg_s = f"{cg:8.1f}" if cg is not None else f"{'':>8}"
        ratio_s = f"{ratio:7.2f}" if ratio is not None else f"{'':>7}"
        diff_s = f"{diff:11.1e}" if diff is not None else f"{'':>11}"
        per = f"{1e3 * stepping_s / steps:8.3f}" if steps else f"{'':>8}"
        sps = f"{stepping_s / simulated:8.2f}" if simulated else f"{'':>8}"
        lines.append(f"{name:<58} {wall:9.3f} {sps} {per} {cg_s} {ratio_s} {diff_s}")

    row(f"(a) simulate('aka'), full model, from cached [a] equil.", single["wall_s"], n_steps,
        sim_s, single["cg_iterations"] / n_steps)
    b = res["batch"]
    row(f"(b) simulate_batch, {b['n']} k_back variants (λ+0…{b['shift_mm']:g} mm)", b["wall_s"], None, None,
        float(np.mean(b["cg_iterations"])) / n_steps)
    row(f"    per simulation (ratio = throughput vs (a))", b["per_simulation_s"], n_steps, sim_s,
        None, b["throughput_vs_single"])
    if "one_by_one_s" in b:
        row(f"    the same {b['n']} one by one (ratio = batch throughput vs them)", b["one_by_one_s"],
            None, None, None, b["throughput_vs_one_by_one"])
    precond = res["machine"].get("preconditioner", "jacobi")
    for key, case in res["passive"].items():
        runs = case["runs"]
        ref_ms = runs["tongue_ti"]["ms_per_step"]
        newton = runs["tongue_ti_newton"]["info"]["newton_iterations"] / n_steps
        labels = {"tongue_ti": f"(c) passive linear, {key}: tongue_ti {precond}-PCG, 1 Newton",
                  "tongue_ti_newton": f"    tongue_ti, default Newton ({newton:.2f} per step here)",
                  "tongue_ti_jacobi": "    tongue_ti, Jacobi-PCG, 1 Newton",
                  "scipy_cg": "    SciPy CG + Jacobi (rtol = tongue_ti's 1-Newton solve)",
                  "scipy_splu_each_step": "    SciPy re-assemble + splu every step",
                  "scipy_splu_once": "    SciPy splu factored once (constant matrix)"}
        for name, run in runs.items():
            cg = run["info"].get("cg_iterations")
            cg = cg / n_steps if cg else None
            ratio = None if name == "tongue_ti" else run["ms_per_step"] / ref_ms
            row(labels[name], run["wall_s"], n_steps, sim_s, cg, ratio,
                run["max_node_diff_vs_splu_once_mm"], stepping_s=run["solve_s"])
    if "first_call" in res:
        fc = res["first_call"]
        row(f"(d) fresh process, empty cache: import+simulate, {len(fc['cold'].get('runs', [1]))} runs",
            fc["cold"]["total_s"], None, None)
        row(f"    fresh process, warm cache: import+simulate, {len(fc['warm'].get('runs', [1]))} runs",
            fc["warm"]["total_s"], None, None)
    lines.append("")
    lines.append(f"{n_steps} steps of dt = {1e3 * res['passive']['gravity']['dt_s']:g} ms = {1e3 * sim_s:.0f} ms simulated; "
                 "wall s = median of the timed runs after a warm-up.")
    lines.append("(a) starts from the [a] equilibrium cached by the warm-up call: it times the VCV run "
                 "itself, not the settling.")
    lines.append("(b) ratio = per-simulation throughput of the batch / single run (a), and / the same "
                 "variants run one by one (the fair comparison: the variants cost more than (a)); the "
                 "batch's outer loop is parallel over the simulations (one per CPU thread).")
    g = res["passive"]["gravity"]
    lines.append("(c) wall s = the whole call (set-up + stepping); s/sim s and ms/step = the stepping "
                 "loop alone (one kernel launch / the Python loop over the steps).")
    lines.append(f"    ratio = this row's ms/step / tongue_ti {precond}-PCG 1-Newton ms/step (> 1: "
                 f"tongue_ti faster); max|dx| = largest node difference to SciPy splu-once over all "
                 f"{n_steps + 1} states. {g['n_dofs']} free DOFs; the one-sided floor penalty is "
                 "included the same way in both (active where the predictor x + dt·v is below the floor).")
    lines.append("    SciPy splu factored once wins because the matrix is constant (linear material): "
                 "the full model's tangent changes every step (corotation, activation stiffening, "
                 "muscles, contact), which is what the 'splu every step' row costs.")
    lines.append("    default Newton re-evaluates the floor contacts at each Newton iterate (implicit "
                 "contact), so where the floor chatters (gravity) it solves a slightly different "
                 "problem than the linearly implicit step of SciPy and the 1-Newton row; on the lift "
                 "case it is the same solution at about twice the work (a second iteration confirms "
                 "convergence).")
    for key, case in res["passive"].items():
        r = case["runs"]
        ti_f = r["tongue_ti"]["info"].get("factorizations")
        lines.append(f"    {key}: floor contact set changed in {r['scipy_splu_once']['info']['floor_contact_changes']} "
                     f"of {n_steps} steps ({r['scipy_splu_once']['info']['factorizations']} distinct sets = "
                     f"splu-once factorisations, cached); tongue_ti {precond} factorisations: {ti_f}; "
                     f"max displacement {r['scipy_splu_once']['max_displacement_mm']:.2f} mm.")
    if "first_call" in res:
        fc = res["first_call"]
        lines.append(f"(d) cold: empty caches, so it compiles the kernels and settles the [a] equilibrium; "
                     f"warm: the same cache folder again (Taichi offline cache + the equilibrium cached "
                     f"on disk; loading the cached kernels still runs LLVM code generation); import alone "
                     f"{fc['cold']['import_s']:.2f} s / {fc['warm']['import_s']:.2f} s; cold − warm "
                     f"≈ {fc['cold']['total_s'] - fc['warm']['total_s']:.1f} s.")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="few repeats, batch of 8 (smoke run)")
    ap.add_argument("--arch", choices=("cpu", "gpu"), default="cpu", help="tongue_ti.init(arch=...)")
    ap.add_argument("--batch", type=int, default=None, help="batch size of (b) (default 64; 8 with --quick)")
    ap.add_argument("--batch-repeats", type=int, default=None, help="timed runs of (b) (default 2; 1 with --quick)")
    ap.add_argument("--shift-mm", type=float, default=2.0,
                    help="(b): GGp and STY λ of k_back raised by 0 … this (mm) on a grid")
    ap.add_argument("--repeats", type=int, default=None, help="timed runs of (a) and (c) (default 15 and 5; 2 with --quick)")
    ap.add_argument("--no-first-call", action="store_true", help="skip (d)")
    ap.add_argument("--output", default=str(HERE / "results.json"), help="where to write the numbers")
    ap.add_argument("--silent", action="store_true", help="print only the table")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    res = run_benchmark(args)
    res["total_benchmark_s"] = time.perf_counter() - t0
    res["machine"]["load_average_end"] = load_average()
    res["figures"] = figures(res)  # each headline number with its machine, load and commit
    res["provenance"] = provenance_line(res)
    out = Path(args.output)
    out.write_text(json.dumps(res, indent=1, default=float) + "\n")  # kept if the table fails
    table = format_table(res)
    res["table"] = table.splitlines()
    out.write_text(json.dumps(res, indent=1, default=float) + "\n")
    print()
    print(table)
    print(f"\nwritten {args.output} (benchmark took {res['total_benchmark_s']:.0f} s)")
    print(f"where the figures come from (README, Performance): {res['provenance']}")


if __name__ == "__main__":
    main()
