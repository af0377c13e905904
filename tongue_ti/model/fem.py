"""Finite-element entry points on any quad mesh, and a NumPy reference of the element.

The NumPy functions here are the readable reference that the Taichi kernels in
``tongue_ti.kernels`` are tested against; the simulator never calls them in its hot loop.

Element: plane-strain bilinear quadrilateral (Q4), isotropic linear material.  At ν → 0.5 a
fully integrated Q4 locks, so the default integration is *selective-reduced* (Hughes 1980): the
shear (μ) part with 2×2 Gauss points, the volumetric (λ) part with the single centre point.  For
Q4 the centre-point volumetric term equals the mean-dilatation B-bar term exactly, because
``detJ · ∂N/∂x`` is bilinear in (ξ, η).

Units: lengths mm, moduli Pa (converted to N/mm² = 1e-6 Pa inside), thickness mm, forces N,
stiffness N/mm.
"""
from __future__ import annotations

import numpy as np

PA_TO_N_PER_MM2 = 1.0e-6

# Natural coordinates of the four corners, counter-clockwise.
CORNERS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
GAUSS_2X2 = CORNERS / np.sqrt(3.0)


def lame_parameters(E, nu):
    """(λ, μ) in the units of ``E``."""
    E = np.asarray(E, dtype=float)
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = E / (2.0 * (1.0 + nu))
    return lam, mu


def shape_gradients(xy, xi, eta):
    """Gradients of the four Q4 shape functions at (ξ, η).

    Returns ``(dN_dx, detJ)`` with ``dN_dx`` of shape (4, 2) in the coordinates of ``xy``.
    """
    xy = np.asarray(xy, dtype=float)
    dN_dxi = 0.25 * np.array(
        [CORNERS[:, 0] * (1.0 + CORNERS[:, 1] * eta), CORNERS[:, 1] * (1.0 + CORNERS[:, 0] * xi)]
    ).T  # (4, 2): columns d/dξ, d/dη
    J = xy.T @ dN_dxi  # (2, 2): J[k, l] = d x_k / d ξ_l
    detJ = np.linalg.det(J)
    dN_dx = dN_dxi @ np.linalg.inv(J)
    return dN_dx, detJ


def strain_displacement(dN_dx):
    """Voigt B matrix (3, 8) for interleaved DOFs [u0x, u0y, u1x, ...]; γxy engineering."""
    B = np.zeros((3, 8))
    B[0, 0::2] = dN_dx[:, 0]
    B[1, 1::2] = dN_dx[:, 1]
    B[2, 0::2] = dN_dx[:, 1]
    B[2, 1::2] = dN_dx[:, 0]
    return B


def element_stiffness(xy, E_pa, nu, thickness_mm, integration="selective"):
    """8×8 plane-strain Q4 stiffness (N/mm).

    ``integration``: ``"selective"`` (locking-free, default) or ``"full"`` (2×2 for both parts,
    the classic locking element, kept for comparison).
    """
    if integration not in ("selective", "full"):
        raise ValueError(f"integration={integration!r}: allowed 'selective', 'full'")
    lam, mu = lame_parameters(E_pa * PA_TO_N_PER_MM2, nu)
    D_mu = mu * np.diag([2.0, 2.0, 1.0])
    D_lam = lam * np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    K = np.zeros((8, 8))
    for xi, eta in GAUSS_2X2:
        dN, detJ = shape_gradients(xy, xi, eta)
        B = strain_displacement(dN)
        D = D_mu + (D_lam if integration == "full" else 0.0)
        K += thickness_mm * detJ * B.T @ D @ B
    if integration == "selective":
        dN, detJ = shape_gradients(xy, 0.0, 0.0)
        B = strain_displacement(dN)
        K += thickness_mm * 4.0 * detJ * B.T @ D_lam @ B
    return K


def element_stress(xy, u, E_pa, nu, integration="selective"):
    """Stress (Pa) at the four 2×2 Gauss points, rows [σxx, σyy, σxy], plane strain."""
    lam, mu = lame_parameters(E_pa, nu)
    u = np.asarray(u, dtype=float).reshape(8)
    out = np.zeros((4, 3))
    if integration == "selective":
        dN0, _ = shape_gradients(xy, 0.0, 0.0)
        vol = (strain_displacement(dN0) @ u)[:2].sum()
    for g, (xi, eta) in enumerate(GAUSS_2X2):
        dN, _ = shape_gradients(xy, xi, eta)
        eps = strain_displacement(dN) @ u
        tr = vol if integration == "selective" else eps[0] + eps[1]
        out[g] = [lam * tr + 2 * mu * eps[0], lam * tr + 2 * mu * eps[1], mu * eps[2]]
    return out


def polar_rotation_angle(F):
    """Angle θ of the rotation R in the polar decomposition F = R U (2×2)."""
    return np.arctan2(F[1, 0] - F[0, 1], F[0, 0] + F[1, 1])


def _rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def element_parts(xy, E_pa, nu, thickness_mm):
    """Selective-reduced element split: (K_shear (8, 8) from 2×2 Gauss, k_v = λ·t·A0 (N/mm),
    centre gradients g (4, 2)), so that K = K_shear + k_v b bᵀ with b = vec(g)."""
    lam, mu = lame_parameters(E_pa * PA_TO_N_PER_MM2, nu)
    K = np.zeros((8, 8))
    for xi, eta in GAUSS_2X2:
        dN, detJ = shape_gradients(xy, xi, eta)
        B = strain_displacement(dN)
        K += thickness_mm * detJ * B.T @ (mu * np.diag([2.0, 2.0, 1.0])) @ B
    g, det0 = shape_gradients(xy, 0.0, 0.0)
    return K, float(lam * thickness_mm * 4.0 * det0), g


def element_energy(X, x, E_pa, nu, thickness_mm, formulation="corotational"):
    """Strain energy (N·mm) of one selective-reduced element, rest corners X (4, 2), current x.

    Corotational: W = ½ u_lᵀ K_shear u_l + ½ k_v (det F − 1)², u_l = Rᵀx − X, R the polar
    rotation of F at the centre.  Linear: W = ½ uᵀ K u with the small-strain matrix.
    """
    X, x = np.asarray(X, float), np.asarray(x, float)
    if formulation == "linear":
        u = (x - X).reshape(8)
        return 0.5 * u @ element_stiffness(X, E_pa, nu, thickness_mm) @ u
    K, kv, g = element_parts(X, E_pa, nu, thickness_mm)
    F = x.T @ g
    u_l = (x @ _rot(polar_rotation_angle(F)) - X).reshape(8)
    return 0.5 * u_l @ K @ u_l + 0.5 * kv * (np.linalg.det(F) - 1.0) ** 2


def element_force(X, x, E_pa, nu, thickness_mm, formulation="corotational"):
    """Internal force (4, 2) N, the exact gradient of :func:`element_energy`."""
    X, x = np.asarray(X, float), np.asarray(x, float)
    if formulation == "linear":
        return (element_stiffness(X, E_pa, nu, thickness_mm) @ (x - X).reshape(8)).reshape(4, 2)
    K, kv, g = element_parts(X, E_pa, nu, thickness_mm)
    F = x.T @ g
    theta = polar_rotation_angle(F)
    R = _rot(theta)
    u_l = (x @ R - X).reshape(8)
    f_l = (K @ u_l).reshape(4, 2)
    f = f_l @ R.T  # rows: R f_l,i
    # dW/dθ · dθ/dx: the rotation depends on x through F.
    c, s = np.cos(theta), np.sin(theta)
    dRt = np.array([[-s, c], [-c, -s]])  # d(Rᵀ)/dθ
    moment = np.sum(f_l * (x @ dRt.T))
    a, b = F[1, 0] - F[0, 1], F[0, 0] + F[1, 1]
    dtheta = np.stack([b * (-g[:, 1]) - a * g[:, 0], b * g[:, 0] - a * g[:, 1]], axis=1) / (
        a * a + b * b
    )
    cof = np.array([[F[1, 1], -F[1, 0]], [-F[0, 1], F[0, 0]]])  # ∂det F / ∂F
    return f + moment * dtheta + kv * (np.linalg.det(F) - 1.0) * (g @ cof.T)


def assemble_stiffness(nodes_mm, quads, E_pa, nu, thickness_mm, integration="selective"):
    """Global stiffness (2N × 2N, N/mm), dense for small meshes, scipy.sparse CSR otherwise."""
    nodes_mm = np.asarray(nodes_mm, float)
    quads = np.asarray(quads, int)
    E = np.broadcast_to(np.asarray(E_pa, float), (len(quads),))
    n_dof = 2 * len(nodes_mm)
    rows, cols, vals = [], [], []
    for e, q in enumerate(quads):
        Ke = element_stiffness(nodes_mm[q], E[e], nu, thickness_mm, integration)
        dofs = np.stack([2 * q, 2 * q + 1], axis=1).reshape(8)
        rows.append(np.repeat(dofs, 8))
        cols.append(np.tile(dofs, 8))
        vals.append(Ke.reshape(64))
    rows, cols, vals = map(np.concatenate, (rows, cols, vals))
    if n_dof <= 2000:
        K = np.zeros((n_dof, n_dof))
        np.add.at(K, (rows, cols), vals)
        return K
    import scipy.sparse as sp  # only for large test meshes

    return sp.csr_matrix((vals, (rows, cols)), shape=(n_dof, n_dof))


def reference_static_solve(nodes_mm, quads, E_pa, nu, thickness_mm, fixed_nodes, nodal_forces_n,
                           integration="selective"):
    """The linear static solve with the NumPy element (the test reference of
    :func:`static_solve`): same arguments, displacements (N, 2) in mm.
    """
    K = assemble_stiffness(nodes_mm, quads, E_pa, nu, thickness_mm, integration)
    n = len(nodes_mm)
    free = np.ones(2 * n, bool)
    fixed = np.asarray(fixed_nodes, int)
    free[2 * fixed] = False
    free[2 * fixed + 1] = False
    f = np.asarray(nodal_forces_n, float).reshape(2 * n)
    u = np.zeros(2 * n)
    if isinstance(K, np.ndarray):
        u[free] = np.linalg.solve(K[np.ix_(free, free)], f[free])
    else:
        import scipy.sparse.linalg as spla

        Kf = K[free][:, free]
        u[free] = spla.spsolve(Kf.tocsc(), f[free])
    return u.reshape(n, 2)


def static_solve(nodes_mm, quads, E_pa, nu, thickness_mm, fixed_nodes, nodal_forces_n,
                 formulation="linear", *, tol=1e-10, max_iter=None, integration="selective",
                 return_info=False):
    """Static equilibrium of a quad mesh under nodal forces, solved by the Taichi kernels.

    Parameters
    ----------
    nodes_mm : array_like
        (N, 2) rest positions (mm).
    quads : array_like
        (E, 4) counter-clockwise node ids.
    E_pa : float or array_like
        Young's modulus (Pa), a scalar or one per element.
    nu : float
        Poisson's ratio, in [0, 0.5).
    thickness_mm : float
        Out-of-plane thickness (mm).
    fixed_nodes : array_like
        Ids of the nodes held at zero displacement.
    nodal_forces_n : array_like
        (N, 2) applied forces (N).
    formulation : {"linear", "corotational"}
        "linear": one CG solve; "corotational": Newton iterations, each a CG solve.
    tol : float
        Relative residual of the solves (and of Newton).
    max_iter : int, optional
        CG iterations per solve at most (default 40·N + 100).
    integration : {"selective", "full"}
        Selective-reduced (default; no locking at ν → 0.5) or full 2×2 Gauss integration.
    return_info : bool
        Also return the solver's statistics.

    Returns
    -------
    u_mm : numpy.ndarray
        (N, 2) displacements (mm).
    info : dict
        With ``return_info``: ``newton_iterations``, ``cg_iterations``,
        ``relative_residual``.

    Raises
    ------
    ValueError
        For arrays of the wrong shape, node ids out of range, a non-positive modulus or
        thickness, ν outside [0, 0.5), non-finite forces or an unknown formulation.
    FloatingPointError
        When the solve produced non-finite displacements.
    """
    from ..kernels.static import solve_static  # Taichi only when used

    nodes_mm = np.ascontiguousarray(nodes_mm, dtype=np.float64)
    quads = np.ascontiguousarray(quads, dtype=np.int32)
    if nodes_mm.ndim != 2 or nodes_mm.shape[1] != 2:
        raise ValueError(f"nodes_mm must have shape (N, 2), got {nodes_mm.shape}")
    if quads.ndim != 2 or quads.shape[1] != 4:
        raise ValueError(f"quads must have shape (E, 4), got {quads.shape}")
    if quads.min() < 0 or quads.max() >= len(nodes_mm):
        raise ValueError("quads refer to node ids outside 0..N-1")
    E = np.broadcast_to(np.asarray(E_pa, dtype=np.float64), (len(quads),)).copy()
    if not np.all(np.isfinite(E)) or np.any(E <= 0):
        raise ValueError("E_pa must be finite and > 0")
    if not (0.0 <= nu < 0.5):
        raise ValueError(f"nu={nu!r} must lie in [0, 0.5)")
    if not thickness_mm > 0:
        raise ValueError(f"thickness_mm={thickness_mm!r} must be > 0")
    f = np.ascontiguousarray(nodal_forces_n, dtype=np.float64).reshape(len(nodes_mm), 2)
    if not np.all(np.isfinite(f)):
        raise ValueError("nodal_forces_n contains non-finite values")
    if formulation not in ("linear", "corotational"):
        raise ValueError(f"formulation={formulation!r}: allowed 'linear', 'corotational'")
    u, info = solve_static(nodes_mm, quads, E, float(nu), float(thickness_mm),
                           np.asarray(fixed_nodes, dtype=np.int64), f, formulation,
                           tol=tol, max_iter=max_iter, integration=integration)
    return (u, info) if return_info else u


class PassiveBody:
    """A passive elastic quad mesh advanced in time by the fused Taichi step (no muscles, no
    contact): for tests, examples and textbook problems.

    Its time step is backward Euler with one Newton step on the quadratic volumetric energy
    (exact for the linear formulation).

    Parameters
    ----------
    nodes_mm : array_like
        (N, 2) rest positions (mm).
    quads : array_like
        (E, 4) counter-clockwise node ids.
    E_pa : float or array_like
        Young's modulus (Pa), a scalar or one per element.
    nu : float
        Poisson's ratio.
    thickness_mm : float
        Out-of-plane thickness (mm).
    density_kg_m3 : float
        Density (kg/m³); the mass is lumped.
    fixed_nodes, floor_nodes : array_like
        Clamped nodes, and nodes resting on a one-sided floor at their rest height.
    formulation : {"corotational", "linear"}
        The tissue's formulation.
    alpha_per_s, beta_s : float
        Rayleigh damping C = αM + βK (1/s, s).
    k_floor_n_per_mm : float
        The floor's stiffness (N/mm).
    batch : int
        B copies of the state.
    integration : {"selective", "full"}
        The element's integration.

    Attributes
    ----------
    mesh : tongue_ti.kernels.problem.MeshArrays
        The prepared mesh.
    state : tongue_ti.kernels.state.BatchState
        The kernels' arrays.
    time_s : float
        The simulated time (s).
    """

    def __init__(self, nodes_mm, quads, E_pa, nu, thickness_mm, density_kg_m3, fixed_nodes=(),
                 floor_nodes=(), *, formulation="corotational", alpha_per_s=0.0, beta_s=0.0,
                 k_floor_n_per_mm=0.0, batch=1, integration="selective"):
        from ..kernels.problem import prepare_mesh
        from ..kernels.state import BatchState, ContactArrays, MuscleArrays
        from .params import ModelParams

        self.mesh = prepare_mesh(nodes_mm, quads, nu, thickness_mm, fixed_nodes=fixed_nodes,
                                 floor_nodes=floor_nodes, density_kg_m3=density_kg_m3,
                                 integration=integration)
        self.state = BatchState(self.mesh, MuscleArrays.none(self.mesh.n_elements),
                                ContactArrays.none(), int(batch), 1)
        self.alpha, self.beta, self.k_floor = float(alpha_per_s), float(beta_s), float(k_floor_n_per_mm)
        self.corotational = formulation == "corotational"
        self.state.set_params(ModelParams(), **self._kernel_params())
        # without muscles the moduli stay at E_passive: give every element its own E_pa
        self._E = np.broadcast_to(np.asarray(E_pa, float), (self.mesh.n_elements,)).copy()
        self.time_s = 0.0
        self._step = 0

    # the passive body's time step: backward Euler with one Newton step (exact for the linear
    # formulation) on the quadratic volumetric energy, as the textbook references it is tested
    # against; everything else it does not use (no muscles, no contact)
    _PASSIVE_STEP = dict(step_solver="newton", volumetric_energy="quadratic",
                         integrator="backward_euler", newton_iterations=1, newton_tol_mm=1e-5,
                         refactor_cg_iterations=8, activation_onset_mm=0.0,
                         max_penetration_mm=1.0, cg_tol=1e-8, max_cg_iterations=500)

    def _kernel_params(self):
        return dict(self._PASSIVE_STEP, rayleigh_alpha_per_s=self.alpha, rayleigh_beta_s=self.beta,
                    floor_stiffness_n_per_mm=self.k_floor,
                    formulation="corotational" if self.corotational else "linear")

    @property
    def x(self):
        """(B, N, 2) node positions (mm)."""
        return self.state.x

    @property
    def v(self):
        """(B, N, 2) node velocities (mm/s)."""
        return self.state.v

    @property
    def f_ext(self):
        """(B, N, 2) external nodal forces (N), constant between calls; set them in place."""
        return self.state.f_ext

    @property
    def E(self):
        """(B, E) the kernels' modulus array (the element moduli ``E_pa`` are folded into the
        stiffness during a run, so it holds 1.0 then)."""
        return self.state.E

    @property
    def displacement_mm(self):
        """(B, N, 2) displacements from the rest positions (mm)."""
        return self.state.x - self.mesh.X[None]

    def _run(self, n_steps, dt_s, implicit, cg_tol=1e-10, max_cg=2000):
        s = self.state
        from .params import ModelParams

        s.set_params(ModelParams(), **{**self._kernel_params(), "cg_tol": cg_tol,
                                       "max_cg_iterations": max_cg, "E_passive_pa": 1.0,
                                       "E_max_pa": 1.0})
        # E = E_passive when no muscle is active; scale khat per element instead
        mesh = self.mesh
        khat, grad0 = mesh.khat, mesh.grad0
        mesh.khat = khat * self._E[:, None, None]
        mesh.grad0 = grad0.copy()
        mesh.grad0[:, 4, 0] *= self._E
        s.reset_solver()  # each call factors afresh (the moduli may have changed)
        try:
            s.run(self._step, int(n_steps), float(dt_s), rec_every=1 << 30, implicit=implicit)
        finally:
            mesh.khat, mesh.grad0 = khat, grad0
        self._step += int(n_steps)
        self.time_s += n_steps * dt_s
        if s.code.any():
            raise FloatingPointError(f"passive run diverged: status {s.status[s.code > 0][0]}")

    def step_implicit(self, n_steps, dt_s, *, cg_tol=1e-10, max_cg=2000):
        """Advance by implicit steps.

        Parameters
        ----------
        n_steps : int
            Steps.
        dt_s : float
            Step (s).
        cg_tol : float
            Relative residual of each CG solve.
        max_cg : int
            CG iterations per solve at most.

        Returns
        -------
        numpy.ndarray
            (B, len(kernels.step.STATS)) solver statistics.

        Raises
        ------
        FloatingPointError
            When the run diverged.
        """
        self._run(n_steps, dt_s, True, cg_tol, max_cg)
        return self.state.stats.copy()

    def step_explicit(self, n_steps, dt_s):
        """Advance by explicit central-difference steps (stable below :meth:`critical_dt_explicit`).

        Parameters
        ----------
        n_steps : int
            Steps.
        dt_s : float
            Step (s).

        Raises
        ------
        FloatingPointError
            When the run diverged.
        """
        self._run(n_steps, dt_s, False)

    def critical_dt_explicit(self, iterations=60):
        """The stability limit of the explicit step, 2/ω_max with the Rayleigh terms, from a power
        iteration of M⁻¹K on the free DOFs at the rest configuration.

        Parameters
        ----------
        iterations : int
            Power iterations.

        Returns
        -------
        float
            The largest stable step (s).
        """
        from ..kernels import fe

        m = self.mesh
        rng = np.random.default_rng(0)
        p = rng.normal(size=(1, 1, m.n_nodes, 2)) * m.free
        out = np.zeros_like(p)
        lin = np.zeros((1, m.n_elements, 11))
        fe.internal_force(m.X[None].copy(), m.X, m.quads, m.khat, m.grad0, self._E[None], lin,
                          int(self.corotational), out)  # fills the rest linearisation
        lam = 0.0
        for _ in range(iterations):
            fe.stiffness_action(p, m.quads, m.khat, self._E[None], lin, out)
            q = out / m.mass[None, None, :, None] * m.free
            lam = float(np.sum(q * p) / np.sum(p * p))
            p = q / np.linalg.norm(q)
        omega = np.sqrt(max(lam, 1e-300) + self.k_floor / m.mass.min())
        xi = 0.5 * (self.alpha / omega + self.beta * omega)
        return 2.0 / omega * (np.sqrt(1.0 + xi * xi) - xi)


def modal_damping(nodes_mm, quads, E_pa, nu, thickness_mm, density_kg_m3, fixed_nodes,
                  alpha_per_s, beta_s, n_modes=6, inertia_width_mm=None):
    """The lowest undamped modes of a mesh at rest and their Rayleigh damping ratios.

    Solves K φ = ω² M φ (selective-reduced stiffness, lumped mass, ``fixed_nodes`` clamped).

    Parameters
    ----------
    nodes_mm, quads, E_pa, nu, thickness_mm, density_kg_m3, fixed_nodes
        The mesh and its material, as for :class:`PassiveBody`.
    alpha_per_s, beta_s : float
        Rayleigh damping C = αM + βK (1/s, s).
    n_modes : int
        How many modes.
    inertia_width_mm : float, optional
        The mass's out-of-plane width (mm; default the thickness, as
        ``kernels.problem.prepare_mesh``).

    Returns
    -------
    omega_rad_s : numpy.ndarray
        (n_modes,) natural frequencies (rad/s).
    damping_ratio : numpy.ndarray
        (n_modes,) ζ = α/(2ω) + β·ω/2.
    modes : numpy.ndarray
        (n_modes, N, 2) mass-normalised mode shapes.
    """
    K = assemble_stiffness(nodes_mm, quads, E_pa, nu, thickness_mm)
    K = K.toarray() if hasattr(K, "toarray") else K
    from ..kernels.problem import prepare_mesh  # NumPy: the simulator's own lumped mass

    m = np.repeat(prepare_mesh(nodes_mm, quads, nu, thickness_mm,
                               density_kg_m3=density_kg_m3,
                               inertia_width_mm=inertia_width_mm).mass, 2)
    free = np.ones(len(m), bool)
    fixed = np.asarray(fixed_nodes, int)
    free[2 * fixed] = free[2 * fixed + 1] = False
    s = 1.0 / np.sqrt(m[free])
    w2, V = np.linalg.eigh(s[:, None] * K[np.ix_(free, free)] * s[None, :])
    omega = np.sqrt(np.clip(w2[:n_modes], 0.0, None))
    modes = np.zeros((n_modes, len(m)))
    modes[:, free] = (s[:, None] * V[:, :n_modes]).T
    zeta = alpha_per_s / (2.0 * omega) + beta_s * omega / 2.0
    return omega, zeta, modes.reshape(n_modes, -1, 2)
