"""Allocation of the batched arrays that :func:`tongue_ti.kernels.step.run_steps` works on, and
the launches of the kernels on them."""
from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np
from taichi.lang import impl
from taichi.lang.argpack import ArgPack

from . import layout
from .diagnostics import step_potential, system_matrices
from .packs import PACK_TYPES
from .step import run_steps
from .band import band_half_width
from .problem import MeshArrays, MuscleArrays

N_MUSCLES = layout.N_MUSCLES
PRECONDITIONERS = {"jacobi": layout.PRECOND_JACOBI, "band": layout.PRECOND_BAND}
INTEGRATORS = ("backward_euler", "bdf2")


def _flag(value):
    return float(bool(value))


# The kernel's parameter table: the ModelParams field behind each column of ``par``
# (kernels.layout.P_*) and how it is encoded there.  One set of names and defaults, those of
# ModelParams; P_TIME0, the run's start time, is set by the engine.
PARAM_COLUMNS = (
    ("rayleigh_alpha_per_s", layout.P_ALPHA, float),
    ("rayleigh_beta_s", layout.P_BETA, float),
    ("floor_stiffness_n_per_mm", layout.P_KFLOOR, float),
    ("E_passive_pa", layout.P_EPASS, float),
    ("E_max_pa", layout.P_EMAX, float),
    ("c_per_mm", layout.P_C, float),
    ("mu_reflex_s", layout.P_MU, float),
    ("contact_alpha", layout.P_CALPHA, float),
    ("contact_mu", layout.P_CMU, float),
    ("contact_n", layout.P_CN, float),
    ("max_penetration_mm", layout.P_PENMAX, float),
    ("formulation", layout.P_CORO, lambda v: float(v == "corotational")),
    ("cg_tol", layout.P_CGTOL, float),
    ("max_cg_iterations", layout.P_MAXCG, float),
    ("newton_iterations", layout.P_NEWTON, float),
    ("newton_tol_mm", layout.P_NEWTON_TOL, float),
    ("preconditioner", layout.P_PRECOND, lambda v: float(PRECONDITIONERS[v])),
    ("refactor_cg_iterations", layout.P_REFACTOR, float),
    ("chord_check", layout.P_CHORD, _flag),
    ("integrator", layout.P_BDF2, lambda v: float(v == "bdf2")),
    ("activation_onset_mm", layout.P_ONSET, float),
    ("newton_tol_dt_s", layout.P_NEWTON_DT, float),
    ("max_speed_mm_s", layout.P_VMAX, float),
    ("stiffening_exponent", layout.P_EEXP, float),
    ("step_solver", layout.P_POTENTIAL, lambda v: float(v == "incremental_potential")),
    ("volumetric_energy", layout.P_VOLUME, lambda v: float(v == "log_barrier")),
)


def kernel_param_values(params, **changes) -> dict:
    """{ModelParams field: value} of :data:`PARAM_COLUMNS` for ``params`` (a ModelParams, or any
    object with those attributes) with ``changes`` over it; unknown names and values outside an
    enumeration raise."""
    from ..errors import UnknownNameError

    names = [name for name, _, _ in PARAM_COLUMNS]
    unknown = sorted(set(changes) - set(names))
    if unknown:
        raise UnknownNameError("kernel parameter", unknown[0] if len(unknown) == 1 else unknown,
                               ", ".join(names), "is not a kernel parameter")
    values = {name: getattr(params, name) for name in names}
    values.update(changes)
    if values["integrator"] not in INTEGRATORS:
        raise ValueError(f"integrator={values['integrator']!r}: allowed {sorted(INTEGRATORS)}")
    if values["preconditioner"] not in PRECONDITIONERS:
        raise ValueError(f"preconditioner={values['preconditioner']!r}: allowed "
                         f"{sorted(PRECONDITIONERS)}")
    return values


def long_terms(muscles: MuscleArrays, half_width: int):
    """The muscle couplings that do not fit in the band of half-width ``half_width``; they
    enter the preconditioner as rank-one Woodbury terms (kernels/band.py).

    Returns fib_long (F,) and seg_long (P,): the slot of a fibre's dT/dl·g gᵀ term, or of the
    geometric term T/L·n nᵀ of the segment from point j to j+1, or −1 when it fits; and
    slot_fib, slot_seg (m,): the fibre of each slot and its segment (−1 for the fibre's
    g gᵀ term); a layout without any gives one empty slot (−1, −1)."""
    F = max(muscles.n_fibres, 1)
    fib_long = np.full(F, -1, np.int32)
    seg_long = np.full(len(muscles.pt_node), -1, np.int32)
    slot_fib, slot_seg = [], []
    pts = muscles.pt_node
    for f in range(muscles.n_fibres):
        a, z = muscles.fib_start[f], muscles.fib_start[f + 1]
        nodes = pts[a:z][pts[a:z] >= 0]
        if len(nodes) and 2 * nodes.max() + 1 - 2 * nodes.min() > half_width:
            fib_long[f] = len(slot_fib)
            slot_fib.append(f)
            slot_seg.append(-1)
        for j in range(a, z - 1):
            n0, n1 = pts[j], pts[j + 1]
            if n0 >= 0 and n1 >= 0 and 2 * max(n0, n1) + 1 - 2 * min(n0, n1) > half_width:
                seg_long[j] = len(slot_fib)
                slot_fib.append(f)
                slot_seg.append(j)
    if not slot_fib:
        slot_fib, slot_seg = [-1], [-1]
    return fib_long, seg_long, np.asarray(slot_fib, np.int32), np.asarray(slot_seg, np.int32)


class _ProgramArgPack(ArgPack):
    """A Taichi argpack that frees its buffer only in the Taichi program that made it.

    Taichi 1.7's ``ArgPack.__del__`` frees the pack's buffer in whatever program is current.  A
    pack that outlives ``ti.reset()`` (held by a traceback, e.g. of a Ctrl-C during a launch, or
    by a reference cycle) would then free, in the next program, the buffer of whichever live pack
    reused the dead one's address, and that pack's launch fails with "invalid
    DeviceAllocation".  The old program's buffers are gone with it, so a stale pack frees
    nothing."""

    def __init__(self, members, dtype, entries):
        super().__init__(members, dtype, entries)
        self._runtime = weakref.ref(impl.get_runtime())

    def __del__(self):
        runtime = getattr(self, "_runtime", None)
        if runtime is not None and runtime() is impl.get_runtime():
            super().__del__()


def pack(group, source):
    """The kernels' argpack of ``group`` filled with ``source``'s attributes of the same names
    (the members :data:`tongue_ti.kernels.layout.PACK_MEMBERS` ``[group]``): arrays as they are,
    the one scalar (``n_contact``) as an int."""
    pack_type = PACK_TYPES[group]
    entries = {name: getattr(source, name) for name in layout.PACK_MEMBERS[group]}
    if "n_contact" in entries:
        entries["n_contact"] = int(entries["n_contact"])
    return _ProgramArgPack(pack_type.members, pack_type.dtype, entries)


def record_layout(n_nodes, n_dorsal, n_elements):
    """{name: (slice of a record row, shape)} of ``BatchState.rec``'s last axis, as
    kernels.system.record writes it."""
    layout, at = {}, 0
    for name, shape in (("rec_x", (n_nodes, 2)), ("rec_m", (N_MUSCLES,)), ("rec_cf", (n_dorsal,)),
                        ("rec_pen", (n_dorsal,)), ("rec_E", (n_elements,)), ("rec_gap", ())):
        size = int(np.prod(shape))
        layout[name] = (slice(at, at + size), shape)
        at += size
    return layout


@dataclass
class ContactArrays:
    con_node: np.ndarray  # (D,) int32 dorsal nodes
    palate: np.ndarray  # (S+1, 2) polyline front→back
    enabled: bool = True

    @staticmethod
    def none():
        return ContactArrays(con_node=np.zeros(1, np.int32),
                             palate=np.array([[0.0, 1e6], [1.0, 1e6]]), enabled=False)

    @property
    def n_contact(self):
        return len(self.con_node) if self.enabled else 0


@dataclass
class BatchState:
    """Per-simulation state, scratch and records for B simulations of one mesh."""

    mesh: MeshArrays
    muscles: MuscleArrays
    contact: ContactArrays
    batch: int
    n_records: int
    x: np.ndarray = field(init=False)

    def __post_init__(self):
        B, N, n_el = self.batch, self.mesh.n_nodes, self.mesh.n_elements
        P = len(self.muscles.pt_node)
        F = max(self.muscles.n_fibres, 1)
        D = len(self.contact.con_node)
        self.x = np.repeat(self.mesh.X[None], B, axis=0)
        self.v = np.zeros((B, N, 2))
        self.dv = np.zeros((B, N, 2))
        self.xo = np.zeros((B, N, 2))
        self.vo = np.zeros((B, N, 2))
        self.xp = np.zeros((B, N, 2))
        self.vp = np.zeros((B, N, 2))
        self.E = np.zeros((B, n_el))
        # linearisation, its copy at the step's start, the Gauss barriers (layout.LIN_WIDTH)
        self.lin = np.zeros((B, n_el, layout.LIN_WIDTH))
        self.lin[..., layout.LIN_COS] = 1.0
        self.w = np.zeros((B, 6, N, 2))
        self.f_ext = np.zeros((B, N, 2))
        # each node's floor level now and how the jaw and the hyoid carry it (layout.SUP_*):
        # at rest, carried by nothing until the engine says (Simulator.set_motion)
        self.support = np.zeros((B, N, layout.SUP_WIDTH))
        self.support[:, :, layout.SUP_FLOOR] = self.mesh.floor_y
        self.lam_t = np.zeros((B, 1))
        self.lam_v = np.zeros((B, 1, layout.LAM_WIDTH))  # λ, then the jaw and hyoid (LV_*)
        self.par = np.zeros((B, layout.N_PAR))
        self.mpar = np.ones((B, N_MUSCLES, 3))
        self.seg = np.zeros((B, P, 3))
        self.fstate = np.zeros((B, F, 5))  # T, dT/dl, dT/dl̇, l at the step's base, Ψ_f
        self.mforce = np.zeros((B, N_MUSCLES))
        self.cstate = np.zeros((B, D, layout.C_WIDTH))  # columns layout.C_*
        self.pen = np.zeros((B, D))
        self.allocate_records(self.n_records)
        # code, step, node/element, value; then the element crushed in the failing step (+1; 0 =
        # none) and its area ratio, kept when another check stopped the run first
        self.status = np.zeros((B, layout.ST_WIDTH))  # columns layout.ST_*
        self.stats = np.zeros((B, len(layout.STATS)))  # columns layout.S_*, named by layout.STATS
        self.solver = np.zeros((B, 4))  # factor age, its active set, its h, Woodbury pending
        self.reset_solver()
        hb = band_half_width(self.mesh.quads)
        self.chol = np.zeros((B, 2 * N, 2 * (hb + 1)))  # L by rows, then by columns
        self.fib_long, self.seg_long, self.slot_fib, self.slot_seg = long_terms(self.muscles, hb)
        m = len(self.slot_fib)
        self.ut = np.zeros((B, m, 2 * N))
        self.wb = np.zeros((B, m + 1, 2 * N))  # the last row: scratch of the band solve
        self.sfac = np.zeros((B, m, m + 4))  # chol(I + ŨᵀW), scratch, flag, range

    def allocate_records(self, n_records):
        """Room for ``n_records`` records of every simulation: ``rec`` (B, R, W), one row per
        record (:func:`record_layout`), seen through the views rec_x (B,R,N,2), rec_m (B,R,7),
        rec_cf, rec_pen (B,R,D), rec_E (B,R,E) and rec_gap (B,R)."""
        self.n_records = n_records
        layout = record_layout(self.mesh.n_nodes, len(self.contact.con_node), self.mesh.n_elements)
        width = max(sl.stop for sl, _ in layout.values())
        self.rec = np.zeros((self.batch, max(n_records, 1), width))
        for name, (sl, shape) in layout.items():
            setattr(self, name, self.rec[..., sl].reshape(self.rec.shape[:2] + shape))

    @property
    def code(self) -> np.ndarray:
        """(B,) each simulation's status code (``status[:, ST_CODE]``: 0 running or done, > 0
        failed: kernels.layout.STATUS_*), a view: writing into it writes the status."""
        return self.status[:, layout.ST_CODE]

    def reset_solver(self):
        """Forget the preconditioner factor: the next launch factors afresh (after the state
        or the parameters were changed from Python)."""
        self.solver[:] = [-1.0, -1.0, -1.0, 0.0]

    def set_params(self, params, *, rows=slice(None), time0_s=0.0, **changes):
        """Write the kernel parameters of ``rows`` from ``params`` (a ModelParams) with ``changes`` (ModelParams field names) over it: :data:`PARAM_COLUMNS`
        is the one table of names, and ModelParams holds the one set of defaults.  The
        changes are not validated as a ModelParams would be (tests set E_max_pa = E_passive_pa
        = 1 to scale the element matrices themselves), except for the names and the
        enumerations.  ``time0_s``: the run's start time (not a model parameter)."""
        values = kernel_param_values(params, **changes)
        p = self.par[rows]
        for name, col, encode in PARAM_COLUMNS:
            p[..., col] = encode(values[name])
        p[..., layout.P_TIME0] = time0_s

    def packs(self, *groups):
        """The kernels' argpacks of ``groups`` (:data:`tongue_ti.kernels.layout.PACK_MEMBERS`),
        each filled with the arrays of the same names: the mesh's, the muscles', the contact's
        and this state's own.  Built at each launch (a pack refers to the arrays it was given:
        the kernels write into this state's arrays)."""
        sources = {"mesh": self.mesh, "muscles": self.muscles, "contact": self.contact}
        return [pack(g, sources.get(g, self)) for g in groups]

    def run(self, step0, n_steps, dt_s, *, rec_every=1, implicit=True):
        # the Jacobi path is a separate kernel instance, compiled only when a row asks for it
        jacobi = int(bool((self.par[:, layout.P_PRECOND] == layout.PRECOND_JACOBI).any()))
        # so is the one whose bony points move with the jaw and the hyoid
        motion = int(bool((self.par[:, layout.P_MOTION] != 0.0).any()))
        run_steps(*self.packs(*layout.PACK_MEMBERS), int(step0), int(n_steps), int(rec_every),
                  float(dt_s), int(bool(implicit)), jacobi, motion)

    def step_potential(self, v, xo, vo, t_s, h_s, *, set_base=True):
        """Diagnostic (tests): (Φ, smallest centre det F, smallest Gauss det ∂x/∂ξ, ∇Φ (N, 2))
        of simulation 0's incremental potential at velocity ``v`` for a step of size ``h_s``
        from (``xo``, ``vo``) ending at ``t_s`` (:func:`tongue_ti.kernels.diagnostics.step_potential`).
        Overwrites x, v, xo, vo and the muscle and contact state of simulation 0."""
        self.v[0], self.xo[0], self.vo[0] = v, xo, vo
        out = np.zeros(3)
        step_potential(*self.packs("mesh", "muscles", "contact", "control", "state"),
                          float(t_s), float(h_s), int(bool(set_base)), out)
        return out[0], out[1], out[2], -self.w[0, layout.W_F].copy()

    def system_matrices(self, t_s, h_s):
        """Diagnostic (tests, research): (SPD flag, A, P⁻¹) for simulation 0 at its current state:
        the implicit step's matrix A = M + h C + h² K and the banded preconditioner's inverse,
        full 2N × 2N with the fixed DOFs included (:func:`tongue_ti.kernels.diagnostics.system_matrices`)."""
        n = 2 * self.mesh.X.shape[0]
        A, Pinv = np.zeros((n, n)), np.zeros((n, n))
        ok = system_matrices(*self.packs(*layout.PACK_MEMBERS), float(t_s), float(h_s), A, Pinv)
        return ok, A, Pinv

    def settle_params(self, alpha_per_s=None, extra_alpha_per_s=0.0):
        """Set, in every row of ``par``, the columns a settle changes, and return what they held
        (for :meth:`restore_params`): the Rayleigh α to ``alpha_per_s`` (None: each row's own)
        plus ``extra_alpha_per_s`` (1/s), the start time to 0 and the integrator to backward
        Euler (a settle needs damping, not accuracy)."""
        cols = [layout.P_ALPHA, layout.P_TIME0, layout.P_BDF2]
        saved = (cols, self.par[:, cols].copy())
        if alpha_per_s is not None:
            self.par[:, layout.P_ALPHA] = alpha_per_s
        self.par[:, layout.P_ALPHA] += extra_alpha_per_s
        self.par[:, layout.P_TIME0] = 0.0
        self.par[:, layout.P_BDF2] = 0.0
        return saved

    def restore_params(self, saved):
        """Write back the columns of ``par`` that :meth:`settle_params` returned."""
        cols, values = saved
        self.par[:, cols] = values
