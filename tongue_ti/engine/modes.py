"""Damped modes of a settled posture, and the damping rule of docs/model.md (Mass and damping).

A posture is linearised about its equilibrium from the model's own discrete force: the gradient
G(v) of the implicit step's incremental potential (``BatchState.step_potential``: inertia, tissue,
floor, muscles with the reflex μ·l̇, contact with μ_c·ṗ, Rayleigh damping) is differentiated in
the end-of-step velocity v at v = 0, which gives the step's exact Jacobian

    J(h) = ∂G/∂v = M + h·C + h²·K,

since x = x₀ + h·v and every rate is (·(x) − ·(x₀))/h.  Three step sizes h separate the lumped
mass M, the damping C (Rayleigh αM + βK, the reflex μ·dT/dl along the fibres, the contact's
μ_c·pⁿ) and the tangent stiffness K (tissue with its rotation terms, muscle tension and its
geometric term, floor, contact n·α_c·pⁿ⁻¹).  The Newton matrix that the time step solves with
(``BatchState.system_matrices``) approximates J (it drops the corotational rotation terms and
takes the contact's chord slope); :func:`kernel_matrices` splits it the same way as a check.
The moduli stay those of the posture (the incremental potential holds them over a step), so the
change of the activation-stiffened moduli with the muscle forces is not part of K.

The modes solve (M s² + C s + K) φ = 0.  A mode's natural frequency is ω = |s| and its damping
ratio ζ = −Re(s)/|s|: for an oscillatory mode (complex pair) that is the ζ of
s = −ζω ± iω√(1 − ζ²); a real s does not oscillate and the formula gives ζ = 1.  **The lowest
mode** is the eigenvalue with the smallest |s|, oscillatory or not: the slowest free motion of
the posture, the one a movement's end excites most (the whole-tongue motions sit at the bottom
of the spectrum).  The lowest *oscillatory* mode is reported beside it.  The rule: ζ ≥ 0.7 for
the lowest mode of every target posture (vowels settled without the palate, the [k] targets with
it), the damping chosen by :func:`smallest_alpha_for_rule` before any VCV is run.

This is a study module: it uses the engine (``Simulator``) and the API (``equilibria``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ZETA_MIN = 0.7  # the rule's damping ratio (docs/model.md, Mass and damping)
VOWELS = ("a", "i", "u")
CONSONANTS = ("k_front", "k_back")
TARGETS = VOWELS + CONSONANTS
# step sizes of the Jacobian fit J(h) = M + hC + h²K (s): any three distinct positive values
# give the same split (it is exact); these keep the three terms within a few decades of each other
FIT_STEPS_S = (1e-3, 2e-3, 4e-3)


@dataclass(frozen=True)
class Linearisation:
    """M, C, K of a settled posture on its free DOFs (:func:`linearise`).

    Attributes
    ----------
    target : str
        The posture's name.
    palate : bool
        Settled with the palate.
    free_dofs : numpy.ndarray
        (n,) indices into the (2N,) DOF vector x0, y0, x1, ….
    nodes_mm : numpy.ndarray
        (N, 2) the posture (mm).
    mass : numpy.ndarray
        (n,) the diagonal of M (N·s²/mm).
    damping : numpy.ndarray
        (n, n) C (N·s/mm).
    stiffness : numpy.ndarray
        (n, n) K (N/mm).
    alpha_per_s : float
        The Rayleigh α inside ``damping`` (1/s), so that :meth:`with_alpha` gives C for
        another α without a new linearisation.
    mass_error : float
        The fit's M against the lumped mass (relative).
    fit_residual : float
        The largest relative misfit of the three-step quadratic fit of J(h) at a fourth h (a
        check that J is quadratic in h; NaN when not checked).
    contact_nodes : tuple of int
        The nodes in contact with the palate.
    """

    target: str
    palate: bool
    free_dofs: np.ndarray  # (n,) indices into the (2N,) DOF vector x0, y0, x1, ...
    nodes_mm: np.ndarray  # (N, 2) the posture
    mass: np.ndarray  # (n,)
    damping: np.ndarray  # (n, n)
    stiffness: np.ndarray  # (n, n)
    alpha_per_s: float
    mass_error: float
    fit_residual: float
    contact_nodes: tuple = ()

    def with_alpha(self, alpha_per_s: float) -> np.ndarray:
        """C with another Rayleigh α.

        Parameters
        ----------
        alpha_per_s : float
            The α (1/s).

        Returns
        -------
        numpy.ndarray
            (n, n) C (N·s/mm).
        """
        return self.damping + np.diag((float(alpha_per_s) - self.alpha_per_s) * self.mass)


@dataclass(frozen=True)
class Mode:
    """One damped mode.

    Attributes
    ----------
    s_per_s : complex
        The eigenvalue s (1/s).
    omega_rad_s : float
        The natural frequency ω = |s| (rad/s).
    zeta : float
        The damping ratio ζ = −Re s / |s|.
    """

    s_per_s: complex
    omega_rad_s: float
    zeta: float

    @property
    def oscillatory(self) -> bool:
        """Whether the mode oscillates (Im s ≠ 0)."""
        return self.s_per_s.imag != 0.0

    @staticmethod
    def of(s) -> "Mode":
        """The mode of an eigenvalue.

        Parameters
        ----------
        s : complex
            The eigenvalue (1/s).

        Returns
        -------
        Mode
        """
        s = complex(s)
        w = abs(s)
        return Mode(s_per_s=s, omega_rad_s=float(w), zeta=float(-s.real / w))


@dataclass(frozen=True)
class PostureModes:
    """The lowest damped modes of one posture (:func:`posture_modes`).

    Attributes
    ----------
    target : str
        The posture's name.
    palate : bool
        Settled with the palate.
    alpha_per_s : float
        The Rayleigh α (1/s).
    lowest : Mode
        The mode with the smallest |s|, oscillatory or not.
    lowest_oscillatory : Mode or None
        The smallest |s| with Im s ≠ 0.
    modes : tuple of Mode
        The computed modes, by |s|.
    """

    target: str
    palate: bool
    alpha_per_s: float
    lowest: Mode
    lowest_oscillatory: Mode | None
    modes: tuple


def _posture_simulator(model, equilibrium, palate):
    """A one-simulation Simulator holding ``equilibrium``'s λ, positions and moduli."""
    from .simulator import Simulator

    sim = Simulator(model, batch=1, palate=palate, n_records=1)
    sim.set_schedule(0, [0.0], np.asarray(equilibrium.lambda_mm, float)[None])
    sim.set_positions(0, equilibrium.nodes_mm)
    sim.state.E[0] = equilibrium.youngs_modulus_pa
    return sim


def _fit(jacobians, steps_s):
    """(M, C, K) of J(h) = M + hC + h²K from J at three step sizes."""
    h = np.asarray(steps_s, float)
    inv = np.linalg.inv(np.stack([np.ones(3), h, h * h], axis=1))
    stack = np.stack(jacobians)
    return [np.tensordot(inv[k], stack, axes=1) for k in range(3)]


def _step_jacobian(sim, x0, h_s, idx, eps_mm):
    """J(h) = ∂G/∂v on the DOFs ``idx`` by central differences of the step gradient, the
    velocity perturbed so that positions move by ``eps_mm``."""
    s = sim.state
    zero = np.zeros_like(x0)
    # twice: the first call computes the corotational state at x0, the second takes it as the
    # step's base (with the fibre lengths and penetrations at x0: every rate is 0 at v = 0)
    s.step_potential(zero, x0, zero, 0.0, h_s)
    s.step_potential(zero, x0, zero, 0.0, h_s)
    eps_v = eps_mm / h_s
    n = len(idx)
    J = np.zeros((n, n))
    dv = np.zeros(x0.size)
    for j, d in enumerate(idx):
        dv[d] = eps_v
        gp = s.step_potential(dv.reshape(x0.shape), x0, zero, 0.0, h_s, set_base=False)[3]
        dv[d] = -eps_v
        gm = s.step_potential(dv.reshape(x0.shape), x0, zero, 0.0, h_s, set_base=False)[3]
        dv[d] = 0.0
        J[:, j] = (gp.reshape(-1)[idx] - gm.reshape(-1)[idx]) / (2.0 * eps_v)
    return J


def _perturbation_mm(equilibrium):
    """The FD step in position: far below the smallest penetration of a node in contact (the
    contact force pⁿ has a kink at p = 0 and curvature ∝ p^(n−2) near it), 1e-6 mm otherwise."""
    pen = np.asarray(equilibrium.penetration_mm, float)
    pen = pen[pen > 0]
    return float(min(1e-6, 1e-3 * pen.min())) if len(pen) else 1e-6


def linearise(model, equilibrium, *, palate, target="", steps_s=FIT_STEPS_S,
              check_fit=True) -> Linearisation:
    """M, C, K of a settled posture from the step gradient's exact Jacobian (about 1 s per step
    size).

    Parameters
    ----------
    model : TongueModel
        The tongue.
    equilibrium : Equilibrium
        A settled posture of ``model``.
    palate : bool
        Whether it was settled with the palate.
    target : str
        Its name, kept in the result.
    steps_s : sequence of float
        The three step sizes h of the fit J(h) = M + hC + h²K (s).
    check_fit : bool
        Measure ``fit_residual`` at a fourth step size (else it is NaN).

    Returns
    -------
    Linearisation
    """
    sim = _posture_simulator(model, equilibrium, palate)
    free = sim.mesh_arrays.free.reshape(-1) > 0
    idx = np.nonzero(free)[0]
    x0 = np.asarray(equilibrium.nodes_mm, float).copy()
    eps = _perturbation_mm(equilibrium)
    jac = [_step_jacobian(sim, x0, h, idx, eps) for h in steps_s]
    M, C, K = _fit(jac, steps_s)
    mass = np.repeat(sim.mesh_arrays.mass, 2)[idx]
    mass_error = float(np.abs(M - np.diag(mass)).max() / mass.max())
    # the fit's check: J at a fourth step size against M + hC + h²K
    fit_residual = float("nan")
    if check_fit:
        h4 = 3.0 * steps_s[-1]
        J4 = _step_jacobian(sim, x0, h4, idx, eps)
        fit_residual = float(np.abs(J4 - (M + h4 * C + h4 * h4 * K)).max() / np.abs(J4).max())
    pen = np.asarray(equilibrium.penetration_mm, float)
    contact = tuple(int(n) for n in np.nonzero(pen > 0)[0]) if palate else ()
    return Linearisation(target=target, palate=bool(palate), free_dofs=idx, nodes_mm=x0,
                         mass=mass, damping=C, stiffness=K,
                         alpha_per_s=float(model.params.rayleigh_alpha_per_s),
                         mass_error=mass_error, fit_residual=fit_residual, contact_nodes=contact)


def kernel_matrices(model, equilibrium, *, palate, steps_s=FIT_STEPS_S):
    """M, C, K on the free DOFs from the Newton matrix of the implicit step: a check of
    :func:`linearise`.

    The matrix (``BatchState.system_matrices``, A(h) = M + hC + h²K with the approximations
    of the module docstring) is split at three step sizes.

    Parameters
    ----------
    model : TongueModel
        The tongue.
    equilibrium : Equilibrium
        A settled posture of ``model``.
    palate : bool
        Whether it was settled with the palate.
    steps_s : sequence of float
        The three step sizes (s).

    Returns
    -------
    list of numpy.ndarray
        [M, C, K], each (n, n).
    """
    sim = _posture_simulator(model, equilibrium, palate)
    free = sim.mesh_arrays.free.reshape(-1) > 0
    x0 = np.asarray(equilibrium.nodes_mm, float)
    zero = np.zeros_like(x0)
    mats = []
    for h in steps_s:
        sim.state.step_potential(zero, x0, zero, 0.0, h)
        sim.state.step_potential(zero, x0, zero, 0.0, h)
        mats.append(sim.state.system_matrices(0.0, h)[1][np.ix_(free, free)])
    return _fit(mats, steps_s)


def quadratic_eigenvalues(mass, damping, stiffness, *, n_modes=12, dense=False,
                          vectors=False):
    """The eigenvalues of (M s² + C s + K) φ = 0 with the smallest |s|, from the companion
    form [[0, I], [−M⁻¹K, −M⁻¹C]].

    Parameters
    ----------
    mass : array_like
        (n,) the diagonal of M.
    damping, stiffness : array_like
        (n, n) C and K.
    n_modes : int
        How many eigenvalues (conjugates both kept).
    dense : bool
        All 2n by LAPACK (seconds for 442 DOFs); else the smallest by ARPACK in shift-invert
        about 0 (a factorisation of K).
    vectors : bool
        Also return the displacement parts φ.

    Returns
    -------
    s : numpy.ndarray
        (n_modes,) complex eigenvalues (1/s), sorted by |s|.
    phi : numpy.ndarray
        (n, n_modes), only with ``vectors``.
    """
    m = np.asarray(mass, float)
    C, K = np.asarray(damping, float), np.asarray(stiffness, float)
    n = len(m)
    if dense or n_modes >= 2 * n - 2:
        L = np.block([[np.zeros((n, n)), np.eye(n)], [-K / m[:, None], -C / m[:, None]]])
        w, V = np.linalg.eig(L)
    else:
        import scipy.linalg as sla
        from scipy.sparse.linalg import LinearOperator, eigs

        lu = sla.lu_factor(K)

        def inverse(y):  # L⁻¹y: z₂ = y₁, K z₁ = −(M y₂ + C y₁)
            y = np.asarray(y).reshape(-1)
            y1, y2 = y[:n], y[n:]
            z1 = -sla.lu_solve(lu, m * y2 + C @ y1)
            return np.concatenate([z1, y1])

        # a real operator and a wide Krylov space: 0.07 s for 442 DOFs where a complex one with
        # ARPACK's default width took 4 s; eigenvalues within 1e-11 of the dense ones
        op = LinearOperator((2 * n, 2 * n), matvec=inverse, dtype=float)
        mu, V = eigs(op, k=n_modes, which="LM", tol=1e-10, ncv=min(2 * n - 1, max(40, 3 * n_modes)),
                     v0=np.ones(2 * n))
        w = 1.0 / mu
    order = np.lexsort((w.imag, np.abs(w)))[:n_modes]
    w = w[order]
    # exact conjugate pairs (ARPACK's are equal to round-off): an imaginary part below
    # 1e-9 |s| is a real eigenvalue
    w = np.where(np.abs(w.imag) < 1e-9 * np.abs(w), w.real + 0j, w)
    if vectors:
        return w, V[:n, order]
    return w


def posture_modes(lin: Linearisation, alpha_per_s=None, *, n_modes=12, dense=False) -> PostureModes:
    """The lowest modes of a linearised posture.

    Parameters
    ----------
    lin : Linearisation
        The posture.
    alpha_per_s : float, optional
        The Rayleigh α (1/s; default the model's).
    n_modes : int
        How many modes.
    dense : bool
        Solve densely (:func:`quadratic_eigenvalues`).

    Returns
    -------
    PostureModes
    """
    alpha = lin.alpha_per_s if alpha_per_s is None else float(alpha_per_s)
    s = quadratic_eigenvalues(lin.mass, lin.with_alpha(alpha), lin.stiffness, n_modes=n_modes,
                              dense=dense)
    modes = tuple(Mode.of(x) for x in s)
    osc = [md for md in modes if md.oscillatory]
    return PostureModes(target=lin.target, palate=lin.palate, alpha_per_s=alpha,
                        lowest=modes[0], lowest_oscillatory=osc[0] if osc else None, modes=modes)


def target_equilibria(model=None, targets=None) -> dict:
    """The five target postures as the damping rule takes them: the vowels settled without the
    palate (they do not reach it), k_front and k_back with it (muscles and contact active).

    Parameters
    ----------
    model : TongueModel, optional
        The tongue (default: the shipped one).
    targets : optional
        A table as :func:`tongue_ti.model.control.resolve_targets` takes it (default the package's).

    Returns
    -------
    dict
        {name: Equilibrium}.
    """
    from ..model.control import resolve_targets
    from ..model.params import TongueModel
    from .simulate import equilibria

    model = model or TongueModel.default()
    table = resolve_targets(targets, model.muscles.rest_lambda_mm())
    out = {}
    for names, palate in ((VOWELS, False), (CONSONANTS, True)):
        eqs = equilibria([table[n] for n in names], palate=palate, model=model, names=list(names))
        out.update(zip(names, eqs))
    return out


def target_linearisations(model=None, targets=None) -> dict:
    """The five target postures linearised (:func:`target_equilibria`, :func:`linearise`).

    Parameters
    ----------
    model : TongueModel, optional
        The tongue (default: the shipped one).
    targets : optional
        A targets table (default the package's).

    Returns
    -------
    dict
        {name: Linearisation}.
    """
    from ..model.params import TongueModel

    model = model or TongueModel.default()
    eqs = target_equilibria(model, targets)
    return {name: linearise(model, eq, palate=name in CONSONANTS, target=name)
            for name, eq in eqs.items()}


def rule_table(linearisations: dict, alpha_per_s=None, *, n_modes=12) -> dict:
    """Every linearised posture's modes at one α.

    Parameters
    ----------
    linearisations : dict
        {name: Linearisation}.
    alpha_per_s : float, optional
        The Rayleigh α (1/s; default each model's).
    n_modes : int
        Modes per posture.

    Returns
    -------
    dict
        {name: PostureModes}.
    """
    return {name: posture_modes(lin, alpha_per_s, n_modes=n_modes)
            for name, lin in linearisations.items()}


def rule_margin(linearisations: dict, alpha_per_s, *, zeta_min=ZETA_MIN,
                oscillatory=False) -> float:
    """By how much the damping rule holds at one α.

    Parameters
    ----------
    linearisations : dict
        {name: Linearisation}.
    alpha_per_s : float
        The Rayleigh α (1/s).
    zeta_min : float
        The rule's damping ratio (0.7).
    oscillatory : bool
        Judge the lowest oscillatory mode instead (a stricter reading).

    Returns
    -------
    float
        min over the postures of ζ(lowest mode) − ``zeta_min`` (≥ 0: the rule holds).
    """
    worst = np.inf
    for pm in rule_table(linearisations, alpha_per_s).values():
        md = pm.lowest_oscillatory if oscillatory else pm.lowest
        if md is not None:
            worst = min(worst, md.zeta)
    return float(worst - zeta_min)


def smallest_alpha_for_rule(linearisations: dict, *, zeta_min=ZETA_MIN, oscillatory=False,
                            hi_per_s=400.0, tol_per_s=0.05) -> float:
    """The smallest Rayleigh α at which the lowest mode of every linearised posture has
    ζ ≥ ``zeta_min``.

    A scan (steps of 5 1/s from 0) for the first α that meets the rule, then bisection to
    ``tol_per_s``.  Only α changes: M, K and the other damping terms are those of the
    linearisations (the postures do not depend on α).  Rerun it when the targets change:
    ``smallest_alpha_for_rule(target_linearisations(model, targets))``.

    Parameters
    ----------
    linearisations : dict
        {name: Linearisation} (:func:`target_linearisations`).
    zeta_min : float
        The rule's damping ratio (0.7).
    oscillatory : bool
        Judge the lowest oscillatory mode instead.
    hi_per_s : float
        The largest α tried (1/s).
    tol_per_s : float
        The bisection's tolerance (1/s).

    Returns
    -------
    float
        α (1/s).

    Raises
    ------
    ValueError
        When no α up to ``hi_per_s`` meets the rule.
    """
    def ok(a):
        return rule_margin(linearisations, a, zeta_min=zeta_min, oscillatory=oscillatory) >= 0

    if ok(0.0):
        return 0.0
    lo = 0.0
    for a in np.arange(5.0, hi_per_s + 1e-9, 5.0):
        if ok(a):
            hi = float(a)
            break
        lo = float(a)
    else:
        raise ValueError(f"no Rayleigh α up to {hi_per_s:g} 1/s gives ζ ≥ {zeta_min} in every "
                         "target posture's lowest mode")
    while hi - lo > tol_per_s:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi


def speechart_equivalent_alpha_per_s(friction_n_s_per_mm, total_mass, n_nodes) -> float:
    """The Rayleigh α equivalent to a uniform nodal friction (SPEECHart's C = f·I on each DOF):
    equal dissipation in a uniform translation.

    Parameters
    ----------
    friction_n_s_per_mm : float
        The friction f.
    total_mass : float
        The total mass, in f's unit system.
    n_nodes : int
        The number of nodes N.

    Returns
    -------
    float
        α = f·N / Σm = f / mean nodal mass (1/s).
    """
    return float(friction_n_s_per_mm * n_nodes / total_mass)
