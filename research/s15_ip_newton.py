"""S15: one backward-Euler step of the tongue as the minimisation of an incremental potential,
solved by a globalised Newton (PSD Hessian, Armijo backtracking that rejects folded iterates,
step splitting) -- a NumPy/SciPy research prototype for issue 14.

    Φ(x) = ½‖x − x̃‖²_M / h² + (x − x_b)ᵀ C₀ (x − x_b) / (2h)          inertia, Rayleigh damping
           + Ψ_tissue(x) + Ψ_floor(x) + Ψ_muscle(x) + Ψ_contact(x)

x̃ = x_b + h v_b, C₀ = αM + βK₀ with K₀ the step-start warped tissue tangent (the kernel's K_t),
the muscle moduli E lagged to the step start.  Muscles: A = l − λ_f + μ (l − l_b)/h, so
Ψ_f = ∫ T dl = S(A)/(1 + μ/h) with S(A) = ∫₀^A T(a) da (closed form, erfi on the C¹ ramp, the
force cap continues linearly).  Contact (paper eq. 1): F = p^n (α + μ_c (p − p_b)/h) ≥ 0 and
Ψ_c = ∫ F dp.  Tissue, three energies (all selective-reduced: the volumetric part at the centre):

  coro      the shipped energy: ½ u_lᵀ E K̂ u_l (R the polar rotation at the centre) + ½ k_v (J−1)²
  coro_log  the same shear part + k_v (J − 1 − ln J): a barrier at J → 0, same tangent at rest
  nh        compressible neo-Hookean: μ/2 (|F|² − 2 − 2 ln J) at the 2×2 Gauss points (so every
            Gauss point carries a barrier) + λ t A₀ (J₀ − 1 − ln J₀) at the centre

plus, optionally (``--corner-barrier ĵ``, the term that makes strong commands run), an IPC-style
barrier −κ (r − ĵ)² ln(r/ĵ) on each element's corner det J ratio r < ĵ (zero above ĵ, so the rest
tangent is untouched).  The contact penetration is the true distance to the palatal polyline
(continuous; ``--contact kernel`` for the kernel's segment rule, which jumps at vertices).
Newton: PSD Hessian (element eigenvalue projection or the kernel's Gauss–Newton tangent),
Armijo back-tracking that accepts only unfolded iterates (corner det J > 0) that lower Φ, and
step halving when a step cannot be carried.  Findings: research/s15_notes.md.

Modes:  --check  (finite-difference gradient and Hessian, tangent at rest, references)
        --one    (one settle, verbose)       --grid (the robustness grid, results JSON)
        --shipped (the same commands through the shipped Taichi step)
        --trace-shipped (the shipped step's state one step before each failure)
        --table  (markdown tables of every results JSON)

Reused from the package: the mesh arrays (``kernels.problem.prepare_mesh``: K̂, centre
gradients, lumped mass, supports), the layout (fibres, scales, shares, element sets), the
parameters, ``fem.shape_gradients`` for the Gauss-point gradients, ``geometry.jacobian_ratios``,
and as references ``fem.element_force``/``fem.assemble_stiffness``/``muscles.
muscle_forces_reference``.  Reimplemented here (vectorised NumPy): the corotational element
energy/force/exact Hessian, the λ-model potential and its Hessian, the contact (the kernel's
segment projection) and its potential, the floor, the NH element, the Newton/line search.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.special import erfi

import tongue_ti
from tongue_ti.model import fem, geometry
from tongue_ti.model import muscles as mus
from tongue_ti.kernels.problem import prepare_mesh

HERE = os.path.dirname(os.path.abspath(__file__))
PEN_FLOOR_MM = 1.0e-4  # as the kernel: p^(n−1) in dF/dp evaluated at max(p, this)
STY, GGP = mus.MUSCLES.index("STY"), mus.MUSCLES.index("GGp")


def mv(A, v):
    """Batched A v: (E, n, m) × (E, m) → (E, n)."""
    return (A @ v[:, :, None])[:, :, 0]


def mtv(A, v):
    """Batched Aᵀ v."""
    return (v[:, None, :] @ A)[:, 0, :]


def quad_forms(x8, Q):
    """x8ᵀ Q[c] x8 for every element and every c: (E, 8), (C, 8, 8) → (E, C)."""
    return np.sum(np.tensordot(x8, Q, axes=([1], [1])) * x8[:, None, :], axis=2)


# ============================================================================================
# The problem: static arrays of the default tongue
# ============================================================================================
class Tongue:
    def __init__(self, model=None, palate=True, formulation="coro_log", hessian="proj",
                 corner_barrier=0.0, barrier_kappa=10.0, contact="distance",
                 contact_hessian="tangent"):
        self.model = model = model or tongue_ti.TongueModel.default()
        p = self.p = model.params
        mesh = model.mesh
        self.ma = ma = prepare_mesh(mesh.nodes, mesh.quads, p.nu, p.thickness_mm,
                                    fixed_nodes=mesh.fixed_nodes, floor_nodes=mesh.floor_nodes,
                                    density_kg_m3=p.density_kg_m3)
        assert formulation in ("coro", "coro_log", "nh"), formulation
        assert hessian in ("proj", "gn", "exact"), hessian
        self.formulation, self.hessian = formulation, hessian
        self.X = ma.X
        self.N = len(self.X)
        self.quads = ma.quads.astype(np.int64)
        self.nE = len(self.quads)
        self.khat = ma.khat  # (E, 8, 8) shear part per Pa
        self.g0 = ma.grad0[:, :4, :].copy()  # (E, 4, 2) centre gradients
        self.kv_hat = ma.grad0[:, 4, 0].copy()  # λ t A0 per Pa
        self.mass = ma.mass
        self.free = ma.free.reshape(-1) > 0
        self.floor_y = ma.floor_y
        self.floor = self.floor_y > -1e29
        self.k_floor = p.floor_stiffness_n_per_mm
        # Gauss-point gradients (E, 4, 4, 2) and weights t·detJ (E, 4), for nh and fold checks
        G = np.zeros((self.nE, 4, 4, 2))
        w = np.zeros((self.nE, 4))
        for e, q in enumerate(self.quads):
            for g, (xi, eta) in enumerate(fem.GAUSS_2X2):
                G[e, g], w[e, g] = fem.shape_gradients(self.X[q], xi, eta)
        self.Gg, self.wg = G, w * p.thickness_mm
        self.nu = p.nu
        # corner Jacobians: det J at corner i of a bilinear quad is ¼ (x_{i+1} − x_i) × (x_{i−1} − x_i)
        # = ½ x8ᵀ Qc[i] x8, a quadratic form; min over the element of det J is at a corner
        Qc = np.zeros((4, 8, 8))
        S = np.array([[0.0, 1.0], [-1.0, 0.0]])  # e1 × e2 = e1ᵀ S e2
        for i in range(4):
            D1 = np.zeros((2, 8))
            D2 = np.zeros((2, 8))
            a, b, c = i, (i + 1) % 4, (i - 1) % 4
            D1[:, 2 * b:2 * b + 2] += np.eye(2)
            D1[:, 2 * a:2 * a + 2] -= np.eye(2)
            D2[:, 2 * c:2 * c + 2] += np.eye(2)
            D2[:, 2 * a:2 * a + 2] -= np.eye(2)
            Qc[i] = 0.25 * (D1.T @ S @ D2 + D2.T @ S.T @ D1)
        self.Qc = Qc
        X8 = self.X[self.quads].reshape(self.nE, 8)
        self.Jc0 = 0.5 * quad_forms(X8, Qc)  # (E, 4) rest corner det J
        assert np.all(self.Jc0 > 0)
        self.area0 = ma.detj_gauss.sum(axis=1)
        # optional IPC-style corner barrier, zero (and flat to second order) above r = ĵ:
        # b(r) = −κ_e (r − ĵ)² ln(r / ĵ) for r = det J_corner / rest < ĵ, κ_e = k·E_e·t·A0_e
        self.contact_rule = contact
        self.contact_hessian = contact_hessian
        self.jhat = float(corner_barrier)
        self.barrier_kappa = float(barrier_kappa)
        # element DOFs and COO index patterns
        dof = np.stack([2 * self.quads, 2 * self.quads + 1], axis=2).reshape(self.nE, 8)
        self.edof = dof
        self.e_rows = np.repeat(dof, 8, axis=1).reshape(-1)
        self.e_cols = np.tile(dof, (1, 8)).reshape(-1)
        # free-DOF numbering
        self.n_dof = 2 * self.N
        self.fidx = np.full(self.n_dof, -1)
        self.fidx[self.free] = np.arange(self.free.sum())
        self.n_free = int(self.free.sum())
        self._muscle_setup()
        self.palate = bool(palate)
        self.con_node = np.asarray(mesh.dorsal_nodes, np.int64)
        self.pal = np.asarray(model.vocal_tract.palate, float)
        self.rest_lambda = model.muscles.rest_lambda_mm()
        self.mass_dof = np.repeat(self.mass, 2)

    # -- muscles ---------------------------------------------------------------------------
    def _muscle_setup(self):
        lay, p = self.model.muscles, self.p
        rho, cap = np.array(self.model.rho_n()), np.array(self.model.force_cap_n())
        scale, share = lay.fibre_scale(), lay.fibre_share()
        pt_node, pt_xy, seg_a, seg_b, seg_f, fib_m = [], [], [], [], [], []
        for f, fib in enumerate(lay.fibres):
            k0 = len(pt_node)
            for j, n in enumerate(fib.nodes):
                pt_node.append(int(n))
                pt_xy.append(np.nan_to_num(fib.bony_mm[j]))
            for j in range(len(fib.nodes) - 1):
                seg_a.append(k0 + j)
                seg_b.append(k0 + j + 1)
                seg_f.append(f)
            fib_m.append(mus.MUSCLES.index(fib.muscle))
        self.pt_node = np.array(pt_node)
        self.pt_xy = np.array(pt_xy)
        self.seg_a, self.seg_b, self.seg_f = map(np.array, (seg_a, seg_b, seg_f))
        self.fib_m = np.array(fib_m)
        self.nF = len(fib_m)
        self.fib_scale = scale
        self.fib_rho = rho[self.fib_m] * share
        self.fib_cap = cap[self.fib_m] * share
        self.c = p.c_per_mm
        self.mu = p.mu_reflex_s
        self.delta = p.activation_onset_mm
        s_cap = np.log1p(self.fib_cap / self.fib_rho) / self.c
        d = self.delta
        self.A_cap = np.where(s_cap >= 0.5 * d, s_cap + 0.5 * d, np.sqrt(2 * d * s_cap))
        self.S_cap = self._S_uncapped(self.A_cap)
        # fibre point pairs for the g gᵀ term (mesh points only)
        pi, pj, pf = [], [], []
        for f in range(self.nF):
            pts = [k for k in range(len(pt_node)) if self._pt_fib(k) == f and pt_node[k] >= 0]
            for a in pts:
                for b in pts:
                    pi.append(a)
                    pj.append(b)
                    pf.append(f)
        self.pair_i, self.pair_j, self.pair_f = map(np.array, (pi, pj, pf))
        self.elem_member = lay.element_membership(self.nE)  # (E, 7)
        self.F_sat = np.array(p.F_sat_n)

    def _pt_fib(self, k):
        if not hasattr(self, "_ptf"):
            ptf = np.zeros(len(self.pt_node), int)
            ptf[self.seg_a] = self.seg_f
            ptf[self.seg_b] = self.seg_f
            self._ptf = ptf
        return self._ptf[k]

    def _S_uncapped(self, A):
        """∫₀^A ρ (exp(c s(a)) − 1) da (no cap), per fibre."""
        rho, c, d = self.fib_rho, self.c, self.delta
        A = np.maximum(A, 0.0)
        if d > 0:
            k = c / (2 * d)
            a1 = np.minimum(A, d)
            s1 = rho * (np.sqrt(np.pi / (4 * k)) * erfi(np.sqrt(k) * a1) - a1)
            a2 = np.maximum(A, d)
            s2 = rho * ((np.exp(c * (a2 - 0.5 * d)) - np.exp(0.5 * c * d)) / c - (a2 - d))
            return s1 + s2
        return rho * (np.expm1(c * A) / c - A)

    def tension(self, A):
        """T(A) and dT/dA per fibre (recruitment ramp, cap)."""
        d, c, rho = self.delta, self.c, self.fib_rho
        Ap = np.maximum(A, 0.0)
        if d > 0:
            s = np.where(Ap < d, 0.5 * Ap * Ap / d, Ap - 0.5 * d)
            ds = np.where(Ap < d, Ap / d, 1.0)
        else:
            s, ds = Ap, (A > 0).astype(float)
        e = np.exp(c * s)
        T = rho * (e - 1.0)
        dT = rho * c * e * ds * (A > 0)
        capped = A >= self.A_cap
        return np.where(capped, self.fib_cap, T), np.where(capped, 0.0, dT)

    def muscle_S(self, A):
        capped = A > self.A_cap
        return np.where(capped, self.S_cap + self.fib_cap * (A - self.A_cap),
                        self._S_uncapped(np.minimum(A, self.A_cap)))

    def fibre_geometry(self, x):
        pos = np.where(self.pt_node[:, None] >= 0, x[np.maximum(self.pt_node, 0)], self.pt_xy)
        d = pos[self.seg_b] - pos[self.seg_a]
        L = np.linalg.norm(d, axis=1)
        t = d / L[:, None]
        length = np.bincount(self.seg_f, L, minlength=self.nF)
        gp = np.zeros((len(self.pt_node), 2))
        np.add.at(gp, self.seg_b, t)
        np.add.at(gp, self.seg_a, -t)
        return length, L, t, gp

    def lambda_f(self, lam7):
        return np.asarray(lam7)[self.fib_m] * self.fib_scale

    def muscle_forces_state(self, x, v, lam7):
        """Kernel-style tensions at a state (rate = ∂l/∂x · v) and the 7 muscle forces."""
        length, L, t, gp = self.fibre_geometry(x)
        vel = np.where(self.pt_node[:, None] >= 0, v[np.maximum(self.pt_node, 0)], 0.0)
        rate = np.bincount(self.seg_f, np.sum(t * (vel[self.seg_b] - vel[self.seg_a]), axis=1),
                           minlength=self.nF)
        T, _ = self.tension(length - self.lambda_f(lam7) + self.mu * rate)
        return T, np.bincount(self.fib_m, T, minlength=7)

    def moduli(self, forces7):
        p = self.p
        s = np.minimum(1.0, forces7 / self.F_sat)
        s_el = (self.elem_member * s[None, :]).max(axis=1)
        return p.E_passive_pa + (p.E_max_pa - p.E_passive_pa) * np.where(
            s_el > 0, s_el ** p.stiffening_exponent, 0.0)

    # -- contact ---------------------------------------------------------------------------
    def penetration(self, x, kernel=None):
        """p (D,) ≥ 0, the force direction n = −∇p (D, 2) and the curvature 1/|x − v| (D,) of
        a vertex feature (0 on a segment).

        ``contact="distance"`` (default): p is the true distance to the palatal polyline when
        the node is inside: the nearest feature is a segment interior (p = −(x − a)·n, the
        kernel's value) or a vertex v (p = |x − v|, inside by the vertex pseudo-normal), so p is
        continuous.  ``contact="kernel"``: the kernel's rule, −(x − a_s)·n_s of the nearest
        segment s even when its projection is clamped to an end; that p jumps by ≈ p·Δangle where
        the nearest segment switches at a vertex, a discontinuity of Φ that stalls the line
        search (docs: s15_notes.md)."""
        kernel = self.contact_rule == "kernel" if kernel is None else kernel
        P = self.pal
        a = P[:-1]
        e = P[1:] - a
        L2 = np.sum(e * e, axis=1)
        xq = x[self.con_node]  # (D, 2)
        u = np.sum((xq[:, None, :] - a[None]) * e[None], axis=2) / L2[None]
        S = len(a)
        inside = np.ones_like(u, bool)
        inside[:, 0] = u[:, 0] >= 0
        inside[:, S - 1] = u[:, S - 1] <= 1
        uc = np.clip(u, 0, 1)
        q = a[None] + uc[..., None] * e[None]
        dist = np.linalg.norm(q - xq[:, None, :], axis=2)
        s = np.argmin(dist, axis=1)  # first minimum, as the kernel
        r = np.arange(len(xq))
        Lseg = np.sqrt(L2)
        nseg = np.stack([e[:, 1] / Lseg, -e[:, 0] / Lseg], axis=1)  # oral side
        nrm = nseg[s].copy()
        ok = inside[r, s]
        curv = np.zeros(len(xq))
        if kernel:
            signed = np.sum((xq - a[s]) * nrm, axis=1)
            pen = np.where(ok & (signed < 0), -signed, 0.0)
            return pen, nrm, curv
        us = u[r, s]
        at_vertex = (us <= 0) | (us >= 1)
        signed = np.sum((xq - a[s]) * nrm, axis=1)
        pen = np.where(ok & (signed < 0), -signed, 0.0)
        for d in np.nonzero(at_vertex & ok)[0]:
            j = s[d] if us[d] <= 0 else s[d] + 1  # vertex index
            v = P[j]
            pn = nseg[j - 1] + nseg[j] if 0 < j < S else nseg[min(j, S - 1)]
            w = xq[d] - v
            dd = np.linalg.norm(w)
            if dd > 0 and np.dot(w, pn) < 0:
                pen[d] = dd
                nrm[d] = -w / dd
                curv[d] = 1.0 / dd
            else:
                pen[d] = 0.0
        return pen, nrm, curv

    # -- per-step data -----------------------------------------------------------------------
    def step_data(self, xb, vb, t_start, h, lam_end, lam_start):
        st = dict(xb=xb.copy(), vb=vb.copy(), h=h, xt=xb + h * vb)
        _, forces = self.muscle_forces_state(xb, vb, lam_start)
        st["E"] = self.moduli(forces)
        st["lam_f"] = self.lambda_f(lam_end)
        st["l_b"] = self.fibre_geometry(xb)[0]
        st["p_b"] = self.penetration(xb)[0] if self.palate else None
        # constant quadratic part: M/h² + (αM + βK₀)/h
        K0 = self.tissue_K0(xb, st["E"])
        p = self.p
        C = (p.rayleigh_alpha_per_s * sp.diags(self.mass_dof) + p.rayleigh_beta_s * K0)
        st["C"] = C.tocsr()
        st["Hconst"] = (sp.diags(self.mass_dof / h ** 2) + C / h).tocsr()
        return st

    # -- tissue ------------------------------------------------------------------------------
    def _elem(self, x):
        xe = x[self.quads]  # (E, 4, 2)
        F = np.swapaxes(xe, 1, 2) @ self.g0
        return xe, F

    def tissue_K0(self, x, E):
        """The kernel's tangent K_t = R E K̂ Rᵀ + E k_v q qᵀ, as a sparse (2N, 2N) matrix."""
        xe, F = self._elem(x)
        Pm, _, _, _ = self._rotation(F)
        Kl = E[:, None, None] * self.khat
        q = self._cof_grad(F)
        Ke = np.swapaxes(Pm, 1, 2) @ Kl @ Pm + (E * self.kv_hat)[:, None, None] * (
            q[:, :, None] * q[:, None, :])
        return sp.coo_matrix((Ke.reshape(-1), (self.e_rows, self.e_cols)),
                             shape=(self.n_dof, self.n_dof)).tocsr()

    @staticmethod
    def _rotation(F):
        a = F[:, 1, 0] - F[:, 0, 1]
        b = F[:, 0, 0] + F[:, 1, 1]
        r = np.sqrt(a * a + b * b)
        c, s = b / r, a / r
        nE = len(F)
        Pm = np.zeros((nE, 8, 8))  # blockdiag(Rᵀ): u_l = Pm x − X
        dP = np.zeros((nE, 8, 8))  # d Pm / dθ
        for i in range(4):
            Pm[:, 2 * i, 2 * i], Pm[:, 2 * i, 2 * i + 1] = c, s
            Pm[:, 2 * i + 1, 2 * i], Pm[:, 2 * i + 1, 2 * i + 1] = -s, c
            dP[:, 2 * i, 2 * i], dP[:, 2 * i, 2 * i + 1] = -s, c
            dP[:, 2 * i + 1, 2 * i], dP[:, 2 * i + 1, 2 * i + 1] = -c, -s
        return Pm, dP, a, b

    def _cof_grad(self, F):
        """∂J/∂x (E, 8) at the centre."""
        g = self.g0
        q = np.empty((len(F), 8))
        q[:, 0::2] = F[:, 1, 1, None] * g[:, :, 0] - F[:, 1, 0, None] * g[:, :, 1]
        q[:, 1::2] = -F[:, 0, 1, None] * g[:, :, 0] + F[:, 0, 0, None] * g[:, :, 1]
        return q

    def _vol(self, J, kv):
        """U, U', U'' of the centre volumetric term (inf where J ≤ 0 for the barriers)."""
        if self.formulation == "coro":
            return 0.5 * kv * (J - 1) ** 2, kv * (J - 1), kv * np.ones_like(J)
        with np.errstate(divide="ignore", invalid="ignore"):
            U = np.where(J > 0, kv * (J - 1 - np.log(np.where(J > 0, J, 1.0))), np.inf)
            return U, kv * (1 - 1 / J), kv / J ** 2

    def tissue(self, x, E, want=2):
        """(energy, gradient (N, 2), element Hessians (E, 8, 8) before projection, GN Hessian)."""
        xe, F = self._elem(x)
        x8 = xe.reshape(self.nE, 8)
        X8 = self.X[self.quads].reshape(self.nE, 8)
        g = self.g0
        kv = E * self.kv_hat
        J = F[:, 0, 0] * F[:, 1, 1] - F[:, 0, 1] * F[:, 1, 0]
        U, dU, d2U = self._vol(J, kv)
        q = self._cof_grad(F)
        energy = U.sum()
        grad8 = dU[:, None] * q
        if self.jhat > 0:  # corner barrier
            r = 0.5 * quad_forms(x8, self.Qc) / self.Jc0
            act = r < self.jhat
            if act.any():
                if np.any(r[act] <= 0):
                    energy = np.inf
                else:
                    jh = self.jhat
                    kap = (self.barrier_kappa * E * 1e-6 * self.p.thickness_mm * self.area0)[:, None] * np.ones((1, 4))
                    rr = np.where(act, r, jh)
                    lr = np.log(rr / jh)
                    b0 = -kap * (rr - jh) ** 2 * lr
                    b1 = -kap * (2 * (rr - jh) * lr + (rr - jh) ** 2 / rr)
                    b2 = -kap * (2 * lr + 4 * (rr - jh) / rr - (rr - jh) ** 2 / rr ** 2)
                    energy += float(np.sum(np.where(act, b0, 0.0)))
                    dr = np.einsum("cjk,ek->ecj", self.Qc, x8) / self.Jc0[:, :, None]  # (E, 4, 8)
                    grad8 = grad8 + np.einsum("ec,ecj->ej", np.where(act, b1, 0.0), dr)
                    self._barrier = (act, b1, b2, dr)
        else:
            act = None
        H8 = GN = None
        if want >= 2:
            d2J = np.zeros((self.nE, 8, 8))
            A = g[:, :, None, 0] * g[:, None, :, 1] - g[:, :, None, 1] * g[:, None, :, 0]
            d2J[:, 0::2, 1::2] = A
            d2J[:, 1::2, 0::2] = np.transpose(A, (0, 2, 1))
            Hv = d2U[:, None, None] * q[:, :, None] * q[:, None, :] + dU[:, None, None] * d2J
            GNv = d2U[:, None, None] * q[:, :, None] * q[:, None, :]
        if self.formulation in ("coro", "coro_log"):
            Pm, dP, a, b = self._rotation(F)
            Kl = E[:, None, None] * self.khat
            Px = mv(Pm, x8)
            u = Px - X8
            Ku = mv(Kl, u)
            energy += 0.5 * np.sum(u * Ku)
            dPx = mv(dP, x8)
            m = np.sum(Ku * dPx, axis=1)
            al = np.zeros((self.nE, 8))
            be = np.zeros((self.nE, 8))
            al[:, 0::2], al[:, 1::2] = -g[:, :, 1], g[:, :, 0]
            be[:, 0::2], be[:, 1::2] = g[:, :, 0], g[:, :, 1]
            r2 = a * a + b * b
            w = b[:, None] * al - a[:, None] * be
            z = a[:, None] * al + b[:, None] * be
            dth = w / r2[:, None]
            grad8 = grad8 + mtv(Pm, Ku) + m[:, None] * dth
            if want >= 2:
                PKP = np.swapaxes(Pm, 1, 2) @ Kl @ Pm
                KdPx = mv(Kl, dPx)
                v1 = mtv(dP, Ku) + mtv(Pm, KdPx)
                scal = np.sum(dPx * KdPx, axis=1) - np.sum(Ku * Px, axis=1)
                d2th = -(w[:, :, None] * z[:, None, :] + z[:, :, None] * w[:, None, :]) / (r2 ** 2)[:, None, None]
                Hs = (PKP + v1[:, :, None] * dth[:, None, :] + dth[:, :, None] * v1[:, None, :]
                      + scal[:, None, None] * dth[:, :, None] * dth[:, None, :] + m[:, None, None] * d2th)
                H8 = Hs + Hv
                GN = PKP + GNv
        else:  # neo-Hookean deviatoric part at the Gauss points
            mu_e = E * 1e-6 / (2 * (1 + self.nu))
            if want >= 2:
                H8 = Hv.copy()
                GN = GNv.copy()
            for gp in range(4):
                G = self.Gg[:, gp]  # (E, 4, 2)
                Fg = np.swapaxes(xe, 1, 2) @ G
                Jg = Fg[:, 0, 0] * Fg[:, 1, 1] - Fg[:, 0, 1] * Fg[:, 1, 0]
                wmu = self.wg[:, gp] * mu_e
                with np.errstate(divide="ignore", invalid="ignore"):
                    lnJ = np.where(Jg > 0, np.log(np.where(Jg > 0, Jg, 1.0)), -np.inf)
                energy += np.sum(wmu * (0.5 * (np.sum(Fg * Fg, axis=(1, 2)) - 2) - lnJ))
                cof = np.stack([np.stack([Fg[:, 1, 1], -Fg[:, 1, 0]], -1),
                                np.stack([-Fg[:, 0, 1], Fg[:, 0, 0]], -1)], -2)  # ∂J/∂F
                Pst = wmu[:, None, None] * (Fg - cof / Jg[:, None, None])
                grad8 = grad8 + (G @ np.swapaxes(Pst, 1, 2)).reshape(self.nE, 8)
                if want >= 2:
                    B = np.zeros((self.nE, 4, 8))  # f = vec(F) (F00, F01, F10, F11) = B x
                    for k in range(2):
                        for l in range(2):
                            B[:, 2 * k + l, k::2] = G[:, :, l]
                    c4 = cof.reshape(self.nE, 4)
                    Q = np.zeros((4, 4))
                    Q[0, 3] = Q[3, 0] = 1.0
                    Q[1, 2] = Q[2, 1] = -1.0
                    Hf = (np.eye(4)[None] + c4[:, :, None] * c4[:, None, :] / (Jg ** 2)[:, None, None]
                          - Q[None] / Jg[:, None, None]) * wmu[:, None, None]
                    Hx = np.swapaxes(B, 1, 2) @ Hf @ B
                    H8 += Hx
                    GN += Hx  # (the NH Gauss-point part has no simple GN; kept exact)
        if want >= 2 and act is not None and act.any() and np.isfinite(energy):
            act, b1, b2, dr = self._barrier
            Hb = (np.einsum("ec,ecj,eck->ejk", np.where(act, b2, 0.0), dr, dr)
                  + np.einsum("ec,cjk->ejk", np.where(act, b1, 0.0) / self.Jc0, self.Qc))
            H8 = H8 + Hb
            GN = GN + np.einsum("ec,ecj,eck->ejk", np.where(act, b2, 0.0), dr, dr)
        gradN = np.zeros((self.N, 2))
        np.add.at(gradN, self.quads, grad8.reshape(self.nE, 4, 2))
        return energy, gradN, H8, GN

    # -- the incremental potential ------------------------------------------------------------
    def phi(self, x, st, want=0, terms=None):
        """Φ (want 0), with its gradient (N, 2) (want 1) and the PSD Hessian on the free DOFs
        (sparse, want 2).  Returns (Φ, grad, H, parts).  ``terms`` (verification only): the
        subset of {"inertia", "tissue", "floor", "muscle", "contact"} to include (inertia
        includes the damping)."""
        if terms is not None:
            return self._phi_terms(x, st, want, terms)
        h = st["h"]
        dx = (x - st["xt"]).reshape(-1)
        db = (x - st["xb"]).reshape(-1)
        Cdb = st["C"] @ db
        e_in = 0.5 * np.sum(self.mass_dof * dx * dx) / h ** 2
        e_damp = 0.5 * db @ Cdb / h
        e_t, g_t, H8, GN = self.tissue(x, st["E"], want=2 if want >= 2 else 1)
        # floor
        pen_f = np.where(self.floor, np.maximum(self.floor_y - x[:, 1], 0.0), 0.0)
        e_floor = 0.5 * self.k_floor * np.sum(pen_f ** 2)
        # muscles
        length, L, t, gp = self.fibre_geometry(x)
        a_mu = 1.0 + self.mu / h
        A = a_mu * length - st["lam_f"] - self.mu * st["l_b"] / h
        e_mus = np.sum(self.muscle_S(A)) / a_mu
        T, dT = self.tension(A)
        # contact
        e_con = 0.0
        if self.palate:
            pen, nrm, curv = self.penetration(x)
            cn, ca, cm = self.p.contact_n, self.p.contact_alpha, self.p.contact_mu
            p0 = st["p_b"]
            qs = np.maximum(0.0, p0 - ca * h / cm)

            def Gc(q):
                return (ca * q ** (cn + 1) / (cn + 1)
                        + cm / h * (q ** (cn + 2) / (cn + 2) - p0 * q ** (cn + 1) / (cn + 1)))

            act = pen > qs
            e_con = float(np.sum(np.where(act, Gc(pen) - Gc(qs), 0.0)))
        total = e_in + e_damp + e_t + e_floor + e_mus + e_con
        parts = dict(inertia=e_in, damping=e_damp, tissue=e_t, floor=e_floor, muscle=e_mus,
                     contact=e_con)
        if want == 0:
            return total, None, None, parts
        grad = (self.mass_dof * dx / h ** 2 + Cdb / h).reshape(self.N, 2) + g_t
        grad[:, 1] -= self.k_floor * pen_f
        tf = T[self._pt_fib(np.arange(len(self.pt_node)))]
        fm = tf[:, None] * gp
        mesh_pt = self.pt_node >= 0
        np.add.at(grad, self.pt_node[mesh_pt], fm[mesh_pt])
        if self.palate:
            pn = np.maximum(pen, 1e-300)
            Fc = np.where(act, pn ** cn * (ca + cm * (pen - p0) / h), 0.0)
            np.add.at(grad, self.con_node, -Fc[:, None] * nrm)
        grad = grad * self.free.reshape(self.N, 2)
        if want == 1:
            return total, grad, None, parts
        # ---- Hessian (PSD) ----
        if self.hessian == "gn":
            He = GN
        elif self.hessian == "exact":
            He = H8
        else:
            He = H8
            wv, V = np.linalg.eigh(0.5 * (He + np.transpose(He, (0, 2, 1))))
            He = (V * np.maximum(wv, 0.0)[:, None, :]) @ np.swapaxes(V, 1, 2)
        rows, cols, vals = [self.e_rows], [self.e_cols], [He.reshape(-1)]
        # muscle: k g gᵀ (convex in x: k ≥ 0) + T/L (I − t tᵀ) (PSD)
        k_f = dT * a_mu
        pf = self.pair_f
        kk = k_f[pf]
        use = kk != 0
        if use.any():
            gi, gj = gp[self.pair_i[use]], gp[self.pair_j[use]]
            ni, nj = self.pt_node[self.pair_i[use]], self.pt_node[self.pair_j[use]]
            blk = kk[use, None, None] * gi[:, :, None] * gj[:, None, :]
            r = (2 * ni)[:, None, None] + np.arange(2)[None, :, None] + 0 * np.arange(2)[None, None, :]
            c = (2 * nj)[:, None, None] + 0 * np.arange(2)[None, :, None] + np.arange(2)[None, None, :]
            rows.append(r.reshape(-1)), cols.append(c.reshape(-1)), vals.append(blk.reshape(-1))
        Ts = T[self.seg_f]
        Pn = (Ts / L)[:, None, None] * (np.eye(2)[None] - t[:, :, None] * t[:, None, :])
        na, nb = self.pt_node[self.seg_a], self.pt_node[self.seg_b]
        for n1, n2, sgn in ((na, na, 1.0), (nb, nb, 1.0), (na, nb, -1.0), (nb, na, -1.0)):
            ok = (n1 >= 0) & (n2 >= 0) & (Ts != 0)
            if ok.any():
                r = (2 * n1[ok])[:, None, None] + np.arange(2)[None, :, None] + 0 * np.arange(2)[None, None, :]
                c = (2 * n2[ok])[:, None, None] + 0 * np.arange(2)[None, :, None] + np.arange(2)[None, None, :]
                rows.append(r.reshape(-1)), cols.append(c.reshape(-1))
                vals.append((sgn * Pn[ok]).reshape(-1))
        # floor
        fl = np.nonzero(pen_f > 0)[0]
        if len(fl):
            rows.append(2 * fl + 1), cols.append(2 * fl + 1), vals.append(np.full(len(fl), self.k_floor))
        # contact: F'(p) n nᵀ (≥ 0 where F > 0); p^(n−1) floored as the kernel
        if self.palate and act.any():
            pe = np.maximum(pen, PEN_FLOOR_MM)
            dF = np.where(act, cn * pe ** (cn - 1) * (ca + cm * (pen - p0) / h)
                          + cm * pen ** cn / h, 0.0)
            dF = np.maximum(dF, 0.0)
            if self.contact_hessian == "secant":  # the larger of the tangent and the secant F/p
                sec = np.where(act, pe ** (cn - 1) * (ca + cm * (pen - p0) / h), 0.0)
                dF = np.maximum(dF, sec)
            d = np.nonzero(act)[0]
            nd = self.con_node[d]
            blk = dF[d, None, None] * nrm[d, :, None] * nrm[d, None, :]
            # + F ∇²p at a vertex feature: F/|x − v| (I − n nᵀ) (PSD)
            Fc_h = np.where(act, np.maximum(pen, 1e-300) ** cn * (ca + cm * (pen - p0) / h), 0.0)
            blk = blk + (Fc_h[d] * curv[d])[:, None, None] * (np.eye(2)[None] - nrm[d, :, None] * nrm[d, None, :])
            r = (2 * nd)[:, None, None] + np.arange(2)[None, :, None] + 0 * np.arange(2)[None, None, :]
            c = (2 * nd)[:, None, None] + 0 * np.arange(2)[None, :, None] + np.arange(2)[None, None, :]
            rows.append(r.reshape(-1)), cols.append(c.reshape(-1)), vals.append(blk.reshape(-1))
        rows, cols, vals = map(np.concatenate, (rows, cols, vals))
        fr, fc = self.fidx[rows], self.fidx[cols]
        keep = (fr >= 0) & (fc >= 0)
        H = sp.coo_matrix((vals[keep], (fr[keep], fc[keep])), shape=(self.n_free, self.n_free)).tocsr()
        Hc = st["Hconst"][self.free][:, self.free]
        return total, grad, (H + Hc).tocsc(), parts

    def _phi_terms(self, x, st, want, terms):
        """Φ restricted to some terms, by switching the others off (verification)."""
        saved = (self.mass_dof, st["C"], st["Hconst"], self.k_floor, self.fib_rho, self.fib_cap,
                 self.S_cap, self.palate, self.formulation)
        E = st["E"]
        try:
            if "inertia" not in terms:
                self.mass_dof = np.zeros_like(self.mass_dof)
                st["C"] = 0 * st["C"]
                st["Hconst"] = 0 * st["Hconst"]
            if "floor" not in terms:
                self.k_floor = 0.0
            if "muscle" not in terms:
                self.fib_rho = self.fib_rho * 0 + 1e-300
                self.fib_cap = self.fib_cap * 0 + 1e-300
                self.S_cap = self._S_uncapped(self.A_cap)
            if "contact" not in terms:
                self.palate = False
            if "tissue" not in terms:
                st["E"] = E * 0 + 1e-300
            return self.phi(x, st, want)
        finally:
            (self.mass_dof, st["C"], st["Hconst"], self.k_floor, self.fib_rho, self.fib_cap,
             self.S_cap, self.palate, self.formulation) = saved
            st["E"] = E

    # -- feasibility ---------------------------------------------------------------------------
    def min_corner(self, x):
        """Smallest corner det J ratio (current / rest): > 0 iff no element is inverted
        anywhere (det J of a bilinear quad is linear in ξ, η)."""
        x8 = x[self.quads].reshape(self.nE, 8)
        return float((0.5 * quad_forms(x8, self.Qc) / self.Jc0).min())

    def min_detF(self, x):
        """Smallest Gauss-point det J ratio (current / rest) of the mesh."""
        xe = x[self.quads]
        out = np.inf
        for gp in range(4):
            Fg = np.swapaxes(xe, 1, 2) @ self.Gg[:, gp]
            out = min(out, float((Fg[:, 0, 0] * Fg[:, 1, 1] - Fg[:, 0, 1] * Fg[:, 1, 0]).min()))
        return out


# ============================================================================================
# The globalised Newton step and the settle
# ============================================================================================
@dataclass
class Stats:
    steps: int = 0  # accepted (sub-)steps
    splits: int = 0  # step halvings
    newton: int = 0  # Newton iterations (Hessian solves)
    backtracks: int = 0  # line-search halvings
    fold_rejects: int = 0  # trial points rejected because an element folded (or Φ = inf)
    max_newton_step: int = 0
    max_backtracks_step: int = 0
    worst_detJ: float = 1.0  # smallest Gauss-point det J ratio over the accepted steps
    worst_corner: float = 1.0  # smallest corner det J ratio over the accepted steps
    stalls: int = 0  # step attempts that failed (line search stalled or no convergence)
    phi_increase: int = 0  # accepted iterates that raised Φ (must stay 0)
    energy_evals: int = 0  # Φ-only evaluations (line-search trials and predictor choice)
    wall_s: float = 0.0
    newton_hist: dict = field(default_factory=dict)


def feasible(tg, x, opts):
    m = tg.min_corner(x) if opts["fold_check"] == "corner" else tg.min_detF(x)
    return m > opts["min_det"]


def newton_step(tg: Tongue, st, x0, opts, stats: Stats):
    """Minimise Φ from x0; returns (x, ok, Newton iterations, back-tracks).  Every accepted
    iterate lowers Φ and is unfolded; a Newton step below the tolerance ends the iterations
    (taken only if it does not raise Φ: at that size the change is round-off)."""
    tol = opts["tol"]
    x = x0.copy()
    n_it = n_bt = 0
    for it in range(opts["max_newton"]):
        phi_x, g, H, _ = tg.phi(x, st, 2)
        gf = g.reshape(-1)[tg.free]
        try:
            d = spla.spsolve(H, -gf)
        except Exception:
            return x, False, n_it, n_bt
        n_it += 1
        dfull = np.zeros(tg.n_dof)
        dfull[tg.free] = d
        dN = dfull.reshape(tg.N, 2)
        dmax = np.abs(d).max()
        slope = float(gf @ d)
        if not opts["linesearch"]:
            x = x + dN
            if dmax < tol:
                return x, True, n_it, n_bt
            if not np.all(np.isfinite(x)) or np.abs(x).max() > 1e6:
                return x, False, n_it, n_bt
            continue
        if dmax < tol:  # converged: take the last correction if it does not raise Φ
            xt = x + dN
            stats.energy_evals += 1
            if feasible(tg, xt, opts) and tg.phi(xt, st, 0)[0] <= phi_x:
                x = xt
            return x, True, n_it, n_bt
        alpha = 1.0
        accepted = False
        for bt in range(opts["max_backtracks"]):
            xt = x + alpha * dN
            if feasible(tg, xt, opts):
                phi_t = tg.phi(xt, st, 0)[0]
                stats.energy_evals += 1
                if np.isfinite(phi_t) and phi_t <= phi_x + 1e-4 * alpha * slope:
                    accepted = True
                    break
                if not np.isfinite(phi_t):
                    stats.fold_rejects += 1
            else:
                stats.fold_rejects += 1
            if opts.get("ls") == "interp" and feasible(tg, xt, opts) and np.isfinite(phi_t):
                # minimiser of the quadratic through Φ(0), Φ'(0), Φ(α), kept in [0.1α, 0.5α]
                den = 2.0 * (phi_t - phi_x - slope * alpha)
                a_q = -slope * alpha * alpha / den if den > 0 else 0.5 * alpha
                alpha = min(0.5 * alpha, max(0.1 * alpha, a_q))
            else:
                alpha *= 0.5
            n_bt += 1
        if not accepted:
            return x, False, n_it, n_bt
        if phi_t > phi_x:
            stats.phi_increase += 1
        x = xt
    return x, False, n_it, n_bt


def lam_at(t, knots, values):
    return np.array([np.interp(t, knots, values[:, k]) for k in range(7)])


def advance(tg, x, v, t, h, knots, values, opts, stats, depth=0):
    """One step of length h from (x, v) at time t; split into halves when it fails."""
    st = tg.step_data(x, v, t, h, lam_at(t + h, knots, values), lam_at(t, knots, values))
    # predictor: x + h v if it is feasible and not worse than x, else x
    cand = [x]
    xp = x + h * v
    if feasible(tg, xp, opts):
        cand.append(xp)
    phis = [tg.phi(c, st, 0)[0] for c in cand]
    x0 = cand[int(np.argmin(phis))]
    xn, ok, n_it, n_bt = newton_step(tg, st, x0, opts, stats)
    stats.newton += n_it
    stats.backtracks += n_bt
    if ok:
        stats.steps += 1
        stats.max_newton_step = max(stats.max_newton_step, n_it)
        stats.max_backtracks_step = max(stats.max_backtracks_step, n_bt)
        stats.newton_hist[n_it] = stats.newton_hist.get(n_it, 0) + 1
        stats.worst_detJ = min(stats.worst_detJ, tg.min_detF(xn))
        stats.worst_corner = min(stats.worst_corner, tg.min_corner(xn))
        return xn, (xn - x) / h, True
    stats.stalls += 1
    if depth >= opts["max_split"] or not opts["linesearch"]:
        return xn, v, False
    stats.splits += 1
    x1, v1, ok1 = advance(tg, x, v, t, h / 2, knots, values, opts, stats, depth + 1)
    if not ok1:
        return x1, v1, False
    return advance(tg, x1, v1, t + h / 2, h / 2, knots, values, opts, stats, depth + 1)


def static_residual(tg: Tongue, x, lam):
    """max |force| (N) on the free DOFs of the static problem at x (no inertia, no rates)."""
    st = tg.step_data(x, np.zeros_like(x), 0.0, 1e6, lam, lam)
    return float(np.abs(tg.phi(x, st, 1)[1]).max())


def settle(tg: Tongue, lam, opts, verbose=False):
    rest = tg.rest_lambda
    ramp, dt = opts["ramp_s"], opts["dt"]
    knots = np.array([0.0, ramp])
    values = np.array([np.maximum(rest, lam), lam])
    x = tg.X.copy()
    v = np.zeros_like(x)
    stats = Stats()
    t0 = time.time()
    t = 0.0
    n = int(round(opts["t_max"] / dt))
    status, speed = "max_time", np.inf
    for k in range(n):
        x, v, ok = advance(tg, x, v, t, dt, knots, values, opts, stats)
        t = (k + 1) * dt
        if not ok:
            status = "stalled"
            break
        speed = np.abs(v).max()
        if verbose and (k % 20 == 0 or k < 5):
            T, F7 = tg.muscle_forces_state(x, v, lam_at(t, knots, values))
            print(f"t={1e3 * t:6.1f} ms speed {speed:9.3g} mm/s  detJ {tg.min_detF(x):6.3f} corner {tg.min_corner(x):7.4f} "
                  f"STY {F7[STY]:.3f} GGp {F7[GGP]:.3f} N  newton {stats.newton} bt "
                  f"{stats.backtracks} splits {stats.splits}", flush=True)
        if t > ramp and speed < opts["tol_speed"]:
            status = "settled"
            break
        if opts.get("wall_max") and time.time() - t0 > opts["wall_max"]:
            status = "wall_limit"
            break
    stats.wall_s = time.time() - t0
    _, F7 = tg.muscle_forces_state(x, v, lam)
    pen = tg.penetration(x)[0] if tg.palate else np.zeros(1)
    out = dict(status=status, t_end_s=t, residual_speed_mm_s=float(speed),
               static_residual_n=static_residual(tg, x, lam),
               forces_n=F7.tolist(), max_pen_mm=float(pen.max()),
               final_detJ=tg.min_detF(x), final_corner=tg.min_corner(x), **{k: v for k, v in vars(stats).items()})
    out["newton_hist"] = {str(k): v for k, v in sorted(stats.newton_hist.items())}
    return out, x


# ============================================================================================
# Verification
# ============================================================================================
def check(args):
    model = tongue_ti.TongueModel.default()
    rest = model.muscles.rest_lambda_mm()
    rng = np.random.default_rng(1)
    print("== tangent at rest: Hessian of Ψ_tissue at X vs fem.assemble_stiffness (ν = 0.49)")
    Ep = model.params.E_passive_pa
    Klin = fem.assemble_stiffness(model.mesh.nodes, model.mesh.quads, Ep, model.params.nu,
                                  model.params.thickness_mm)
    for form in ("coro", "coro_log", "nh"):
        tg = Tongue(model, palate=False, formulation=form, hessian="exact")
        E = np.full(tg.nE, Ep)
        _, g, H8, GN = tg.tissue(tg.X, E)
        Kx = sp.coo_matrix((H8.reshape(-1), (tg.e_rows, tg.e_cols)), shape=(tg.n_dof,) * 2).toarray()
        print(f"  {form:9s} max|K − K_lin| / max|K_lin| = {np.abs(Kx - Klin).max() / np.abs(Klin).max():.2e}"
              f"   |force at rest| = {np.abs(g).max():.1e} N")
    print("== tissue force vs fem.element_force (shipped corotational energy), random state")
    tg = Tongue(model, palate=False, formulation="coro", hessian="exact")
    x = tg.X + rng.normal(0, 0.4, tg.X.shape) * tg.free.reshape(-1, 2)
    E = Ep * (1 + 3 * rng.random(tg.nE))
    _, g, _, _ = tg.tissue(x, E)
    ref = np.zeros_like(x)
    for e, q in enumerate(tg.quads):
        ref[q] += fem.element_force(tg.X[q], x[q], E[e], model.params.nu, model.params.thickness_mm)
    print(f"  max|f − f_ref| / max|f_ref| = {np.abs(g - ref).max() / np.abs(ref).max():.2e}")
    print("== muscle force vs muscles.muscle_forces_reference (l̇ = 0: x_b = x)")
    lam = rest * np.array([0.9, 0.95, 0.92, 0.6, 0.97, 0.93, 0.9])
    st = tg.step_data(x, np.zeros_like(x), 0.0, 5e-4, lam, lam)
    length = tg.fibre_geometry(x)[0]
    a_mu = 1 + tg.mu / st["h"]
    T, _ = tg.tension(a_mu * length - st["lam_f"] - tg.mu * st["l_b"] / st["h"])
    _, fref = mus.muscle_forces_reference(model.muscles, x, np.zeros_like(x), lam,
                                          np.array(model.rho_n()), np.array(model.force_cap_n()),
                                          onset_mm=model.params.activation_onset_mm)
    fm = np.zeros_like(x)
    gp = tg.fibre_geometry(x)[3]
    tf = T[tg._pt_fib(np.arange(len(tg.pt_node)))]
    ok = tg.pt_node >= 0
    np.add.at(fm, tg.pt_node[ok], -(tf[:, None] * gp)[ok])
    print(f"  max|f − f_ref| = {np.abs(fm - fref).max():.2e} N (max |f_ref| {np.abs(fref).max():.3f} N,"
          f" STY tension {T[tg.fib_m == STY]} of cap {tg.fib_cap[tg.fib_m == STY]})")

    print("== finite differences of Φ (full potential: inertia, damping, tissue, floor, muscles, contact)")
    for form in ("coro", "coro_log", "nh"):
        tg = Tongue(model, palate=True, formulation=form, hessian="exact", corner_barrier=0.6)
        # a state with muscles active (one STY fibre capped), floor and palate contact active
        xb = tg.X.copy()
        x = tg.X + rng.normal(0, 0.15, tg.X.shape)
        x[tg.con_node] += [0.0, 8.0]  # dorsal nodes lifted into the palate
        x[tg.floor] -= [0.0, 0.2]
        x *= tg.free.reshape(-1, 2)
        x += tg.X * (1 - tg.free.reshape(-1, 2))
        xb = x - rng.normal(0, 0.02, x.shape) * tg.free.reshape(-1, 2)
        vb = rng.normal(0, 20, x.shape) * tg.free.reshape(-1, 2)
        st = tg.step_data(xb, vb, 0.0, 5e-4, lam, lam)
        phi0, g, H, parts = tg.phi(x, st, 2)
        pen, _, curv_ = tg.penetration(x)
        nfl = int(np.sum(tg.floor & (x[:, 1] < tg.floor_y)))
        if not np.isfinite(phi0):
            print("  infinite Φ at the test state", form)
            continue
        # directional derivative
        errs = []
        for _ in range(5):
            d = rng.normal(size=x.shape) * tg.free.reshape(-1, 2)
            eps = 1e-6
            fd = (tg.phi(x + eps * d, st)[0] - tg.phi(x - eps * d, st)[0]) / (2 * eps)
            an = float(np.sum(g * d))
            errs.append(abs(fd - an) / max(abs(an), 1e-30))
        # exact Hessian (unprojected) against FD of the gradient
        tgx = Tongue(model, palate=True, formulation=form, hessian="exact", corner_barrier=0.6)
        _, _, Hx, _ = tgx.phi(x, st, 2)
        x8 = x[tgx.quads].reshape(tgx.nE, 8)
        rc = 0.5 * quad_forms(x8, tgx.Qc) / tgx.Jc0
        n_bar = int((rc < 0.6).sum())
        herr = []
        for _ in range(5):
            d = rng.normal(size=x.shape) * tg.free.reshape(-1, 2)
            eps = 1e-6
            gp_ = tgx.phi(x + eps * d, st, 1)[1].reshape(-1)[tg.free]
            gm_ = tgx.phi(x - eps * d, st, 1)[1].reshape(-1)[tg.free]
            fdH = (gp_ - gm_) / (2 * eps)
            an = Hx @ d.reshape(-1)[tg.free]
            herr.append(np.abs(fdH - an).max() / np.abs(an).max())
        term_err = {}
        for term in ("inertia", "tissue", "floor", "muscle", "contact"):
            _, gT, HT, _ = tgx.phi(x, st, 2, terms={term})
            e_g = e_h = 0.0
            for _ in range(3):
                d = rng.normal(size=x.shape) * tg.free.reshape(-1, 2)
                eps = 1e-6
                fd = (tgx.phi(x + eps * d, st, 0, terms={term})[0]
                      - tgx.phi(x - eps * d, st, 0, terms={term})[0]) / (2 * eps)
                an = float(np.sum(gT * d))
                e_g = max(e_g, abs(fd - an) / max(abs(an), 1e-30))
                gp_ = tgx.phi(x + eps * d, st, 1, terms={term})[1].reshape(-1)[tg.free]
                gm_ = tgx.phi(x - eps * d, st, 1, terms={term})[1].reshape(-1)[tg.free]
                hd = HT @ d.reshape(-1)[tg.free]
                e_h = max(e_h, np.abs((gp_ - gm_) / (2 * eps) - hd).max() / max(np.abs(hd).max(), 1e-30))
            term_err[term] = (e_g, e_h)
        print(f"  {form:9s} Φ parts " + ", ".join(f"{k} {v:.3g}" for k, v in parts.items())
              + f"; {int((pen > 0).sum())} nodes in contact ({int((curv_ > 0).sum())} at a vertex, max p {pen.max():.3f} mm), {nfl} on the floor,"
              f" {n_bar} corners in the barrier (ĵ = 0.6, min ratio {rc.min():.3f})")
        print(f"  {form:9s} gradient: max rel. err. of 5 directional derivatives {max(errs):.2e};"
              f"  Hessian·d vs FD of the gradient: max rel. err. {max(herr):.2e}")
        print(f"  {form:9s} per term (gradient, Hessian): " + ", ".join(
            f"{k} {a:.1e}/{b:.1e}" for k, (a, b) in term_err.items()))
    print("  (the contact Hessian uses p^(n−1) at max(p, 1e-4 mm) as the kernel; no node is that"
          " shallow here)")
    print("== contact: the kernel rule against the test's NumPy reference (tests/test_muscles_contact.py),"
          " and the distance rule")
    tgc = Tongue(model, palate=True)
    worst_ref = worst_rules = 0.0
    n_vertex = 0
    for trial in range(40):
        lift = rng.uniform(5.0, 12.0)
        xc = tgc.X + [rng.uniform(-3, 3), lift] + rng.normal(0, 0.3, tgc.X.shape)
        pk, nk, _ = tgc.penetration(xc, kernel=True)
        pd, nd_, cv = tgc.penetration(xc, kernel=False)
        n_vertex += int((cv > 0).sum())
        for d, node in enumerate(tgc.con_node):
            xx_ = xc[node]
            best = (np.inf, None)
            for a, b in zip(tgc.pal[:-1], tgc.pal[1:]):
                e = b - a
                uu = np.clip(np.dot(xx_ - a, e) / np.dot(e, e), 0, 1)
                qq = a + uu * e
                if np.linalg.norm(xx_ - qq) < best[0]:
                    best = (np.linalg.norm(xx_ - qq), (qq, np.array([e[1], -e[0]]) / np.linalg.norm(e)))
            qq, nn = best[1]
            ref = max(0.0, -np.dot(xx_ - qq, nn))
            worst_ref = max(worst_ref, abs(ref - pk[d]))
        worst_rules = max(worst_rules, np.abs(pk - pd).max())
    print(f"  kernel rule vs reference: max |Δp| = {worst_ref:.1e} mm over 40 random lifted states;"
          f" distance rule vs kernel rule: max |Δp| = {worst_rules:.3f} mm ({n_vertex} vertex features)")
    # projection: how indefinite is the exact element Hessian at a strongly deformed state?
    print("== PSD projection: negative parts of the exact Hessians at the test state")
    for form in ("coro", "coro_log", "nh"):
        tgx = Tongue(model, palate=True, formulation=form, hessian="exact")
        _, _, H8, _ = tgx.tissue(x, st["E"])
        w = np.linalg.eigvalsh(0.5 * (H8 + np.transpose(H8, (0, 2, 1))))
        print(f"  {form:9s} elements with a negative eigenvalue: {int((w.min(axis=1) < -1e-12 * w.max()).sum())}"
              f" of {tgx.nE}; most negative / largest = {w.min() / w.max():.2e}")


# ============================================================================================
# Commands and the experiment
# ============================================================================================
def commands(grid_n=4, sty=None, ggp=None):
    rest = tongue_ti.TongueModel.default().muscles.rest_lambda_mm()
    sty = sty if sty is not None else np.round(np.linspace(0.40, 0.72, grid_n), 3)
    ggp = ggp if ggp is not None else np.round(np.linspace(0.40, 0.90, grid_n), 3)
    out = []
    for fs in sty:
        for fg in ggp:
            lam = rest * 1.1
            lam[STY], lam[GGP] = rest[STY] * fs, rest[GGP] * fg
            out.append((f"STY{fs:.2f}/GGp{fg:.2f}", lam))
    return out


def single_commands(fraction=0.5):
    rest = tongue_ti.TongueModel.default().muscles.rest_lambda_mm()
    out = []
    for k, m in enumerate(mus.MUSCLES):
        lam = rest * 1.1
        lam[k] = rest[k] * fraction
        out.append((f"{m} {fraction:.2f}", lam))
    return out


def target_commands():
    """The shipped targets (these settle today): a cross-check of the prototype's physics."""
    from tongue_ti.model.control import resolve_targets

    rest = tongue_ti.TongueModel.default().muscles.rest_lambda_mm()
    return [(f"target {k}", v) for k, v in resolve_targets(None, rest).items()]


def command_list(args):
    cmds = []
    if "grid" in args.sets:
        cmds += commands(args.grid_n)
    if "single" in args.sets:
        cmds += single_commands(0.5)
    if "targets" in args.sets:
        cmds += target_commands()
    if args.only:
        cmds = [c for c in cmds if any(o in c[0] for o in args.only)]
    return cmds


def make_opts(args, dt=None):
    return dict(dt=dt or args.dt, ramp_s=args.ramp_ms * 1e-3, t_max=args.t_max, tol_speed=args.tol_speed,
                tol=args.newton_tol * min(1.0, (dt or args.dt) / 5e-4), max_newton=args.max_newton,
                max_backtracks=args.max_backtracks, max_split=args.max_split,
                linesearch=not args.no_linesearch, min_det=0.0, wall_max=args.wall_max,
                fold_check=args.fold_check, ls=args.ls)


def run_grid(args):
    cmds = command_list(args)
    path = args.out or os.path.join(
        HERE, f"s15_results_{args.formulation}_{args.hessian}_cb{args.corner_barrier:g}_{args.fold_check}"
              + ("_kcontact" if args.contact == "kernel" else "") + ".json")
    done = {}
    if os.path.exists(path):
        done = {(r["name"], r["palate"], r["dt"]): r for r in json.load(open(path))}
    results = list(done.values())
    for dt in args.dts:
        for palate in args.palates:
            tg = Tongue(palate=palate, formulation=args.formulation, hessian=args.hessian,
                        corner_barrier=args.corner_barrier, barrier_kappa=args.barrier_kappa,
                    contact=args.contact, contact_hessian=args.contact_hessian)
            for name, lam in cmds:
                if (name, palate, dt) in done:
                    continue
                r, xf = settle(tg, lam, make_opts(args, dt))
                r["nodes_mm"] = np.round(xf, 6).tolist()
                r.update(name=name, palate=palate, dt=dt, formulation=args.formulation,
                         hessian=args.hessian, corner_barrier=args.corner_barrier,
                         fold_check=args.fold_check, contact=args.contact)
                results.append(r)
                print(f"{name:20s} palate={palate!s:5} dt={1e3 * dt:.1f}ms {r['status']:9s} "
                      f"t={1e3 * r['t_end_s']:5.0f}ms steps {r['steps']:5d} newton {r['newton']:5d} "
                      f"bt {r['backtracks']:4d} (fold {r['fold_rejects']}) splits {r['splits']:3d} "
                      f"detJ {r['worst_detJ']:.3f} corner {r['worst_corner']:.4f} STY {r['forces_n'][STY]:.2f} GGp {r['forces_n'][GGP]:.2f} "
                      f"wall {r['wall_s']:.0f}s", flush=True)
                with open(path, "w") as f:
                    json.dump(results, f, indent=1)


def run_shipped(args):
    """The same commands through the shipped Taichi step: Simulator with the settle protocol of
    this script (ramp, dt, t_max, tol), records every 1 ms for the worst det J, and the
    API's own tongue_ti.equilibria (dt 1 ms, 0.1 s ramp, up to 3 s)."""
    os.environ["TONGUE_TI_EQUILIBRIUM_CACHE"] = "0"
    from tongue_ti.kernels.layout import P_BDF2, P_TIME0
    from tongue_ti.engine.simulate import SETTLED, Simulator

    model = tongue_ti.TongueModel.default()
    rest = model.muscles.rest_lambda_mm()
    cmds = command_list(args)
    names = [c[0] for c in cmds]
    lams = np.array([c[1] for c in cmds])
    corner_tg = Tongue(model, palate=False)
    out = []
    for dt in args.dts:
        for palate in args.palates:
            t0 = time.time()
            B = len(cmds)
            rec_every = max(1, int(round(1e-3 / dt)))
            n_steps_max = int(round(args.t_max / dt))
            sim = Simulator(model, batch=B, palate=palate, n_records=n_steps_max // rec_every + 2)
            s = sim.state
            s.par[:, P_TIME0] = 0.0
            s.par[:, P_BDF2] = 0.0
            ramp = args.ramp_ms * 1e-3
            for b in range(B):
                sim.set_schedule(b, [0.0, ramp], np.array([np.maximum(rest, lams[b]), lams[b]]))
            s.status[:] = 0.0
            s.reset_solver()
            chunk = max(1, int(round(5e-3 / dt)))
            step = 0
            last = np.zeros(B, int)
            speed = np.full(B, np.inf)
            while step < n_steps_max:
                s.run(step, chunk, dt, rec_every=rec_every)
                step += chunk
                running = s.status[:, 0] == 0
                last[running] = step
                speed[running] = np.abs(s.v[running]).max(axis=(1, 2))
                if step * dt > ramp:
                    s.status[running & (speed < args.tol_speed), 0] = SETTLED
                if np.all(s.status[:, 0] != 0):
                    break
            fails = sim.failures(dt, labels=names)
            for b in range(B):
                nfr = min(last[b] // rec_every + 1, s.rec_x.shape[1])
                w = geometry.worst_jacobian_ratio(s.rec_x[b, :nfr], model.mesh)
                wc = min(corner_tg.min_corner(xf) for xf in s.rec_x[b, :nfr])
                code = int(s.status[b, 0])
                status = ("settled" if code == SETTLED else "max_time" if code == 0 else
                          {1: "nonfinite", 2: "penetration", 3: "crushed", 4: "diverged"}.get(code, str(code)))
                out.append(dict(name=names[b], palate=palate, dt=dt, status=status,
                                nodes_mm=np.round(s.x[b], 6).tolist(),
                                t_end_s=float(last[b] * dt if code <= 0 else s.status[b, 1] * dt),
                                worst_detJ_recorded=w["ratio"], worst_corner_recorded=wc,
                                newton=int(s.stats[b, 4]),
                                unconverged_steps=int(s.stats[b, 7]), steps=int(s.stats[b, 0]),
                                forces_n=s.mforce[b].tolist(),
                                message=str(fails.get(b, ""))[:300]))
            print(f"shipped dt={1e3 * dt}ms palate={palate}: " + ", ".join(
                f"{r['name']}:{r['status']}" for r in out[-B:]) + f"  ({time.time() - t0:.0f}s)", flush=True)
    if args.api:
        for palate in args.palates:
            t0 = time.time()
            import importlib

            eqs = importlib.import_module("tongue_ti.engine.simulate").equilibria(
                lams, palate=palate, model=model, names=names, raise_on_failure=False)
            for name, eq in zip(names, eqs):
                if isinstance(eq, BaseException):
                    out.append(dict(name=name, palate=palate, dt="api", status="failed", message=str(eq)[:300]))
                else:
                    w = geometry.worst_jacobian_ratio(eq.nodes_mm, model.mesh)
                    out.append(dict(name=name, palate=palate, dt="api", status="settled",
                                    nodes_mm=np.round(eq.nodes_mm, 6).tolist(),
                                    final_detJ=w["ratio"], final_corner=corner_tg.min_corner(eq.nodes_mm),
                                    t_end_s=eq.settle_time_s,
                                    forces_n=eq.muscle_force_n.tolist()))
            print(f"api palate={palate} ({time.time() - t0:.0f}s)", flush=True)
    path = args.out or os.path.join(HERE, "s15_results_shipped.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)


def _load(path):
    with open(path) as f:
        return json.load(f)


def _sym(status):
    return {"settled": "S", "stuck": "K", "folded": "F", "max_time": "T", "stalled": "X", "wall_limit": "W", "diverged": "D",
            "crushed": "C", "nonfinite": "N", "penetration": "P", "failed": "E"}.get(status, status)


RESIDUAL_OK_N = 1e-2  # a "settled" run whose static residual force exceeds this is stuck, not settled


def _status(r):
    """S settled (slow and in equilibrium), K stuck (slow but out of equilibrium: the line search
    held it against the fold limit), X stalled, T ran to t_max, W wall-clock limit."""
    if r["status"] == "settled" and r.get("static_residual_n", 0.0) > RESIDUAL_OK_N:
        return "stuck"
    if r["status"] == "settled" and r.get("worst_corner", 1.0) <= 0.0:
        return "folded"  # (only without the line search's fold check)
    return r["status"]


def tables(args):
    """Markdown tables from every s15_results_*.json next to this script."""
    import glob

    files = sorted(glob.glob(os.path.join(HERE, "s15_results_*.json")))
    shipped = {}
    configs = {}
    for f in files:
        tag = os.path.basename(f)[len("s15_results_"):-5]
        rows = _load(f)
        if tag.startswith("shipped"):
            shipped.update({(r["name"], r["palate"], r["dt"]): r for r in rows})
        else:
            configs[tag] = {(r["name"], r["palate"], r["dt"]): r for r in rows}
    print("### Summary per configuration (settled: slower than the tolerance and static residual "
          f"< {RESIDUAL_OK_N:g} N, no element inverted; stuck: slow but out of equilibrium; folded: settled with an "
          "inverted corner; stalled: a step that 6 halvings could not carry)\n")
    print("| configuration | dt ms | palate | runs | settled | stuck / folded / stalled / other | Newton its / step (mean, max) "
          "| back-tracks (total, max/step) | step splits | fold rejects | worst Gauss det J | worst corner det J "
          "| Φ increases | wall s / settle |")
    print("|" + "---|" * 14)
    for tag, rows in configs.items():
        for dt in sorted({k[2] for k in rows}):
            for pal in (False, True):
                rs = [r for k, r in rows.items() if k[2] == dt and k[1] == pal]
                if not rs:
                    continue
                ok = [r for r in rs if _status(r) == "settled"]
                stuck = sum(_status(r) == "stuck" for r in rs)
                stall = sum(_status(r) == "stalled" for r in rs)
                stuck += 1000 * sum(_status(r) == "folded" for r in rs)
                steps = sum(r["steps"] for r in rs)
                print(f"| {tag} | {1e3 * dt:g} | {'yes' if pal else 'no'} | {len(rs)} | {len(ok)} | {stuck % 1000} / {stuck // 1000} / {stall} / {len(rs) - len(ok) - stuck % 1000 - stuck // 1000 - stall} "
                      f"| {sum(r['newton'] for r in rs) / max(steps, 1):.2f}, {max(r['max_newton_step'] for r in rs)} "
                      f"| {sum(r['backtracks'] for r in rs)}, {max(r['max_backtracks_step'] for r in rs)} "
                      f"| {sum(r['splits'] for r in rs)} | {sum(r['fold_rejects'] for r in rs)} "
                      f"| {min(r['worst_detJ'] for r in rs):.3f} | {min(r['worst_corner'] for r in rs):.4f} "
                      f"| {sum(r['phi_increase'] for r in rs)} | {np.mean([r['wall_s'] for r in rs]):.1f} |")
    if shipped:
        print("\n### Shipped Taichi step, same commands (S settled, D 'a Newton step diverged', C crushed, T ran to t_max)\n")
        print("| dt | palate | runs | settled | failed | of the settled: folded (recorded Gauss det J ≤ 0) | of the settled: inverted corner | worst corner det J of the settled | Newton its / step | unconverged steps |")
        print("|" + "---|" * 10)
        for dt in sorted({k[2] for k in shipped}, key=str):
            for pal in (False, True):
                rs = [r for k, r in shipped.items() if k[2] == dt and k[1] == pal]
                if not rs:
                    continue
                ok = [r for r in rs if r["status"] == "settled"]
                if dt == "api":
                    fold = sum(r["final_detJ"] <= 0 for r in ok)
                    wc = min([r["final_corner"] for r in ok], default=np.nan)
                    inv = sum(r["final_corner"] <= 0 for r in ok)
                    print(f"| API equilibria (1 ms, 0.1 s ramp) | {'yes' if pal else 'no'} | {len(rs)} | {len(ok)} | "
                          f"{len(rs) - len(ok)} | {fold} (final posture) | {inv} (final posture) | {wc:.4f} | – | – |")
                    continue
                fold = sum(r["worst_detJ_recorded"] <= 0 for r in ok)
                wc = min([r["worst_corner_recorded"] for r in ok], default=np.nan)
                steps = sum(r["steps"] for r in rs)
                inv = sum(r["worst_corner_recorded"] <= 0 for r in ok)
                print(f"| {1e3 * dt:g} ms | {'yes' if pal else 'no'} | {len(rs)} | {len(ok)} | {len(rs) - len(ok)} | {fold} "
                      f"| {inv} | {wc:.4f} | {sum(r['newton'] for r in rs) / max(steps, 1):.2f} "
                      f"| {sum(r['unconverged_steps'] for r in rs)} |")
    # grid maps
    main = configs.get(args.main) if args.main else (next(iter(configs.values())) if configs else None)
    if main:
        names = sorted({k[0] for k in main if "/" in k[0]})
        sty = sorted({n.split("/")[0][3:] for n in names})
        ggp = sorted({n.split("/")[1][3:] for n in names})
        for dt in sorted({k[2] for k in main}):
            for pal in (False, True):
                if not any(k[1] == pal and k[2] == dt for k in main):
                    continue
                print(f"\n### k_back grid, dt {1e3 * dt:g} ms, palate {'on' if pal else 'off'}: prototype "
                      f"({args.main}) status, worst corner det J, STY/GGp force N | shipped status (time ms, worst recorded Gauss det J)\n")
                print("| STY \\ GGp | " + " | ".join(ggp) + " |")
                print("|---|" + "---|" * len(ggp))
                for fs in sty:
                    cells = []
                    for fg in ggp:
                        n = f"STY{fs}/GGp{fg}"
                        r = main.get((n, pal, dt))
                        c = "–" if r is None else (f"{_sym(_status(r))} {r['worst_corner']:.3f}, "
                                                   f"{r['forces_n'][STY]:.1f}/{r['forces_n'][GGP]:.1f}")
                        sh = shipped.get((n, pal, dt))
                        if sh:
                            c += (f" \\| {_sym(sh['status'])} ({1e3 * sh['t_end_s']:.0f} ms, "
                                  f"{sh['worst_detJ_recorded']:+.2f})")
                        cells.append(c)
                    print(f"| {fs} | " + " | ".join(cells) + " |")
        others = sorted({k[0] for k in main if "/" not in k[0]})
        if others:
            print("\n### Single muscles at 0.5 × rest and the shipped targets: prototype status, worst corner "
                  "det J, muscle force N, max node distance to the shipped step's posture (mm) | shipped status, worst recorded Gauss det J\n")
            cols = [(dt, pal) for dt in sorted({k[2] for k in main}) for pal in (False, True)
                    if any(k[1] == pal and k[2] == dt for k in main)]
            print("| command | " + " | ".join(f"dt {1e3 * dt:g} ms, palate {'on' if pal else 'off'}" for dt, pal in cols) + " |")
            print("|---|" + "---|" * len(cols))
            for n in others:
                cells = []
                for dt, pal in cols:
                    r = main.get((n, pal, dt))
                    if r is None:
                        cells.append("–")
                        continue
                    k = mus.MUSCLES.index(n.split()[0]) if not n.startswith("target") else None
                    f = (f"{r['forces_n'][k]:.2f} N" if k is not None else
                         f"GGp {r['forces_n'][GGP]:.2f} STY {r['forces_n'][STY]:.2f}")
                    c = f"{_sym(_status(r))} {r['worst_corner']:.3f}, {f}"
                    sh = shipped.get((n, pal, dt))
                    if sh:
                        if sh["status"] == "settled" and _status(r) == "settled":
                            dist = np.linalg.norm(np.array(sh["nodes_mm"]) - np.array(r["nodes_mm"]), axis=1).max()
                            c += f", Δ {dist:.3f}"
                        c += f" \\| {_sym(sh['status'])} {sh['worst_detJ_recorded']:+.2f}"
                    cells.append(c)
                print(f"| {n} | " + " | ".join(cells) + " |")
        # where the corner barrier works: elements whose corner det J ratio ends below 0.2
        tg = Tongue(palate=False)
        where = {}
        for k, r in main.items():
            if "nodes_mm" not in r:
                continue
            x8 = np.array(r["nodes_mm"])[tg.quads].reshape(tg.nE, 8)
            rc = (0.5 * quad_forms(x8, tg.Qc) / tg.Jc0).min(axis=1)
            for e in np.nonzero(rc < 0.2)[0]:
                where.setdefault(int(e), []).append(float(rc[e]))
        if where:
            mesh = tongue_ti.TongueModel.default().mesh
            print("\n### Elements whose smallest corner det J ratio ends below 0.2 (prototype final postures)\n")
            print("| element (column, row) | corner nodes (column, row) | runs | smallest ratio |")
            print("|---|---|---|---|")
            for e, v in sorted(where.items(), key=lambda z: -len(z[1])):
                c, rw = divmod(e, mesh.n_rows - 1)
                nodes = ", ".join(str(tuple(int(a) for a in divmod(int(n), mesh.n_rows))) for n in tg.quads[e])
                print(f"| {e} ({c}, {rw}) | {nodes} | {len(v)} | {min(v):.3f} |")
        # posture agreement on the grid, where both settled
        d = []
        for k, r in main.items():
            sh = shipped.get(k)
            if sh and sh["status"] == "settled" and _status(r) == "settled" and "nodes_mm" in r:
                d.append((np.linalg.norm(np.array(sh["nodes_mm"]) - np.array(r["nodes_mm"]), axis=1).max(), k[0], k[1], k[2],
                          sh["worst_corner_recorded"]))
        if d:
            print("\n### Where both settled: max node distance prototype vs shipped (mm)\n")
            print("| command | palate | dt ms | max distance mm | shipped worst corner det J |")
            print("|---|---|---|---|---|")
            for dist, n, pal, dt, wc in sorted(d, key=lambda z: (z[1], z[2], z[3])):
                print(f"| {n} | {'on' if pal else 'off'} | {1e3 * dt:g} | {dist:.4f} | {wc:.3f} |")


def trace_shipped(args):
    """The shipped step's failing runs, recorded every step: the smallest corner det J (and its
    element), the smallest Gauss-point ratio and the shortest fibre segment in the last states
    before the "a Newton step diverged" stop."""
    os.environ["TONGUE_TI_EQUILIBRIUM_CACHE"] = "0"
    from tongue_ti.kernels.layout import P_BDF2, P_TIME0
    from tongue_ti.engine.simulate import Simulator

    model = tongue_ti.TongueModel.default()
    rest, mesh = model.muscles.rest_lambda_mm(), model.mesh
    cmds = command_list(args)
    dt = args.dt
    for palate in args.palates:
        n = int(round(0.12 / dt))
        sim = Simulator(model, batch=len(cmds), palate=palate, n_records=n + 1)
        s = sim.state
        s.par[:, P_TIME0] = 0.0
        s.par[:, P_BDF2] = 0.0
        for b, (nm, lam) in enumerate(cmds):
            sim.set_schedule(b, [0.0, args.ramp_ms * 1e-3], np.array([np.maximum(rest, lam), lam]))
        s.status[:] = 0.0
        s.reset_solver()
        s.run(0, n, dt, rec_every=1)
        tg = Tongue(model, palate=False)
        print(f"\n| command (palate {'on' if palate else 'off'}, dt {1e3 * dt:g} ms) | stop | state one step before | "
              "smallest corner det J (element, node) | smallest Gauss det J | shortest fibre segment (muscle) |")
        print("|---|---|---|---|---|---|")
        for b, (nm, lam) in enumerate(cmds):
            code, step = int(s.status[b, 0]), int(s.status[b, 1])
            if code == 0:
                continue
            k = max(0, step - 2)
            x = s.rec_x[b, k]
            x8 = x[tg.quads].reshape(tg.nE, 8)
            rc = 0.5 * quad_forms(x8, tg.Qc) / tg.Jc0
            e = int(np.argmin(rc.min(axis=1)))
            node = int(tg.quads[e][int(np.argmin(rc[e]))])
            L = tg.fibre_geometry(x)[1]
            j = int(np.argmin(L))
            print(f"| {nm} | code {code} at {1e3 * step * dt:.1f} ms | {1e3 * k * dt:.1f} ms | {rc.min():+.3f} "
                  f"({e} {divmod(e, mesh.n_rows - 1)}, {divmod(node, mesh.n_rows)}) "
                  f"| {geometry.jacobian_ratios(x, mesh).min():+.2f} | {L[j]:.3f} mm "
                  f"({mus.MUSCLES[tg.fib_m[tg.seg_f[j]]]}, {divmod(int(tg.pt_node[tg.seg_a[j]]), mesh.n_rows)}→"
                  f"{divmod(int(tg.pt_node[tg.seg_b[j]]), mesh.n_rows) if tg.pt_node[tg.seg_b[j]] >= 0 else 'bone'}) |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="FD gradient/Hessian, rest tangent, references")
    mode.add_argument("--one", nargs=2, type=float, metavar=("STY", "GGP"),
                      help="settle one k_back-like command (fractions of rest λ), verbose")
    mode.add_argument("--grid", action="store_true", help="the robustness grid with the prototype")
    mode.add_argument("--shipped", action="store_true", help="the same commands with the shipped Taichi step")
    mode.add_argument("--table", action="store_true", help="markdown tables of every s15_results_*.json")
    mode.add_argument("--trace-shipped", action="store_true",
                      help="the shipped step's failing settles: the state one step before the stop")
    ap.add_argument("--formulation", default="coro_log", choices=("coro", "coro_log", "nh"))
    ap.add_argument("--hessian", default="proj", choices=("proj", "gn", "exact"),
                    help="proj: element-wise eigenvalue projection of the exact tissue Hessian; "
                         "gn: the kernel's Gauss-Newton tangent; exact: unprojected (may be indefinite)")
    ap.add_argument("--corner-barrier", type=float, default=0.0, metavar="JHAT",
                    help="IPC-style barrier on the corner det J ratio below JHAT (0: off)")
    ap.add_argument("--barrier-kappa", type=float, default=10.0,
                    help="its strength, in units of E_e·t·A0_e (N·mm)")
    ap.add_argument("--fold-check", default="corner", choices=("corner", "gauss"),
                    help="line-search feasibility: det J > 0 at the corners (no inversion anywhere) "
                         "or at the 2×2 Gauss points only")
    ap.add_argument("--contact", default="distance", choices=("distance", "kernel"),
                    help="penetration: true distance to the palate (continuous) or the kernel's "
                         "segment rule (jumps at vertices)")
    ap.add_argument("--contact-hessian", default="tangent", choices=("tangent", "secant"),
                    help="contact Hessian dF/dp (p^(n−1) floored at 1e-4 mm) or max(dF/dp, F/p)")
    ap.add_argument("--ls", default="halve", choices=("halve", "interp"),
                    help="back-tracking: halve α, or the quadratic-interpolation step in [0.1α, 0.5α]")
    ap.add_argument("--no-palate", action="store_true", help="(--one) without the palate")
    ap.add_argument("--palates", default="0,1", help="(--grid/--shipped) comma list of 0/1")
    ap.add_argument("--dt", type=float, default=5e-4)
    ap.add_argument("--dts", default="5e-4,1e-3", help="(--grid/--shipped) comma list")
    ap.add_argument("--ramp-ms", type=float, default=30.0)
    ap.add_argument("--t-max", type=float, default=0.6)
    ap.add_argument("--tol-speed", type=float, default=0.05, help="settled below this speed, mm/s")
    ap.add_argument("--newton-tol", type=float, default=1e-3,
                    help="Newton step ∞-norm (mm) at dt = 0.5 ms (scaled ∝ dt below, as the kernel)")
    ap.add_argument("--max-newton", type=int, default=40)
    ap.add_argument("--max-backtracks", type=int, default=30)
    ap.add_argument("--max-split", type=int, default=6)
    ap.add_argument("--no-linesearch", action="store_true", help="undamped Newton (as shipped)")
    ap.add_argument("--grid-n", type=int, default=4)
    ap.add_argument("--sets", default="grid,single,targets", help="comma list of grid, single, targets")
    ap.add_argument("--only", nargs="*", help="(--grid/--shipped) names containing any of these")
    ap.add_argument("--wall-max", type=float, default=0.0, help="wall-clock limit per settle, s (0: none)")
    ap.add_argument("--api", action="store_true", help="(--shipped) also tongue_ti.equilibria")
    ap.add_argument("--out", help="results JSON path")
    ap.add_argument("--main", default="coro_log_proj_cb0.2_corner",
                    help="(--table) the configuration whose grid is mapped")
    args = ap.parse_args(argv)
    args.palates = [bool(int(p)) for p in args.palates.split(",")]
    args.dts = [float(d) for d in args.dts.split(",")]
    args.sets = args.sets.split(",")
    if args.check:
        check(args)
    elif args.one:
        rest = tongue_ti.TongueModel.default().muscles.rest_lambda_mm()
        lam = rest * 1.1
        lam[STY], lam[GGP] = rest[STY] * args.one[0], rest[GGP] * args.one[1]
        tg = Tongue(palate=not args.no_palate, formulation=args.formulation, hessian=args.hessian,
                    corner_barrier=args.corner_barrier, barrier_kappa=args.barrier_kappa,
                    contact=args.contact, contact_hessian=args.contact_hessian)
        r, x = settle(tg, lam, make_opts(args), verbose=True)
        print(json.dumps(r, indent=1))
    elif args.grid:
        run_grid(args)
    elif args.table:
        tables(args)
    elif args.trace_shipped:
        trace_shipped(args)
    else:
        run_shipped(args)


if __name__ == "__main__":
    main()
