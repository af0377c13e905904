"""TongueModel: the mesh, the vocal tract and the physical parameters, as frozen dataclasses.

Nothing here touches Taichi: a model is plain data that the simulator converts at the kernel
boundary.  :class:`ModelParams` holds every physical and numerical parameter, each numeric one
checked against its range in :data:`PARAM_RANGES`; :class:`TongueModel` the default tongue
(:meth:`TongueModel.default`) or a SPEECHart speaker's (:meth:`TongueModel.from_speechart`).

Examples
--------
>>> from tongue_ti import TongueModel
>>> model = TongueModel.default().with_params(rayleigh_alpha_per_s=40.0)
>>> model.params.dt_s
0.0005
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from . import geometry, muscles


# Columns of the four tracked dorsal nodes (row 12), front to back: two under the hard palate
# near its back end, two under the velum (x ≈ 81, 88, 96, 102 mm at rest).
TRACKED_COLUMNS = (9, 8, 7, 6)


# The time steps the integrator is validated for (s).
DT_RANGE_S = (1e-5, 2e-3)


@dataclass(frozen=True)
class ParamRange:
    """The allowed values of a numeric :class:`ModelParams` field.

    Attributes
    ----------
    lo, hi : float
        The bounds, in ``unit``.
    unit : str
        The field's unit ("" for a pure number).
    why : str
        Where the bounds come from (the default value, the literature).
    lo_open, hi_open : bool
        True when ``lo`` (``hi``) itself is excluded.
    """

    lo: float
    hi: float
    unit: str = ""
    why: str = ""
    lo_open: bool = False
    hi_open: bool = False

    def contains(self, x: float) -> bool:
        """True when ``x`` lies within the range (open ends excluded)."""
        return ((x > self.lo if self.lo_open else x >= self.lo)
                and (x < self.hi if self.hi_open else x <= self.hi))

    def __str__(self):
        text = (f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}"
                f"{')' if self.hi_open else ']'}")
        unit = f" {self.unit}" if self.unit else ""
        return text + unit + (f" ({self.why})" if self.why else "")


def _r(lo, hi, unit="", why="", *, lo_open=False, hi_open=False):
    return ParamRange(float(lo), float(hi), unit, why, lo_open, hi_open)


# Every numeric ModelParams field's range: the physical parameters within about a
# decade of what tongue tissue and speech movements allow (an infinite modulus or damping, or a
# density of 1e300 kg/m³, gave a crushed mesh or a frozen run that reported ok), the solver's
# tolerances within what lets a converged step mean a solved one.
PARAM_RANGES = {
    "E_passive_pa": _r(100, 1e6, "Pa", "soft tissue: 1–100 kPa; the paper's 12.25 kPa"),
    "E_max_pa": _r(100, 1e7, "Pa", "and above E_passive_pa; the paper's 100 kPa"),
    "nu": _r(0, 0.5, "", "0.5 is incompressible, which plane strain cannot take", hi_open=True),
    "thickness_mm": _r(0, 100, "mm", "a midsagittal slice, at most a tongue's width",
                       lo_open=True),
    "density_kg_m3": _r(100, 1e4, "kg/m^3", "soft tissue: 1000–1100"),
    "inertia_width_mm": _r(0, 200, "mm", "a tongue is about 50 mm wide", lo_open=True),
    # α ≥ 1000 /s stops any motion within a millisecond; β = 0.1 s over-damps every mode
    # above 20 rad/s (the defaults: α = 55 /s by the damping rule, β = 2e-4 s)
    "rayleigh_alpha_per_s": _r(0, 1000, "1/s", "mass-proportional damping; 55 by default (the damping rule)"),
    "rayleigh_beta_s": _r(0, 0.1, "s", "stiffness-proportional damping; 2e-4 by default"),
    "floor_stiffness_n_per_mm": _r(0, 1e5, "N/mm", "25 by default"),
    "c_per_mm": _r(0, 10, "1/mm", "Laboissière et al.: 0.112", lo_open=True),
    "mu_reflex_s": _r(0, 1, "s", "0.01 by default"),
    "activation_onset_mm": _r(0, 5, "mm"),
    "rho_n_per_mm2": _r(0, 1, "N/mm^2", "0.005 by default", lo_open=True),
    "force_cap_n_per_mm2": _r(0, 10, "N/mm^2", "0.11 by default", lo_open=True),
    "F_sat_n": _r(0, 100, "N", "each muscle's; the paper's 0.8–2.8 N", lo_open=True),
    "stiffening_exponent": _r(0, 4, "", "1 = the linear law", lo_open=True),
    "contact_alpha": _r(0, 1e4, "", "paper eq. 1: 60", lo_open=True),
    "contact_mu": _r(0, 100, "", "paper eq. 1: 0.5"),
    "contact_n": _r(0, 4, "", "paper eq. 1: 0.8", lo_open=True),
    "dt_s": _r(*DT_RANGE_S, "s", "the steps the integrator is validated for"),
    # a Newton step is judged converged by the size of its correction, which means something
    # only when the linear solve behind it was solved: with cg_tol >= 1 CG returns a zero
    # correction and every step "converges" where it stands (a frozen tongue, reported ok).
    # 1e-2 is ten times the default 1e-3; below 1e-15 is round-off (CG would always stop at
    # max_cg_iterations)
    "cg_tol": _r(1e-15, 1e-2, "", "relative CG residual; 1e-3 by default"),
    "max_cg_iterations": _r(1, 1e5, "", "400 by default"),
    # newton_tol_mm: 1e-2 mm is a tenth of the paper's 0.1 mm contact tolerance and ten times
    # the default 1e-3 mm
    "newton_iterations": _r(1, 1000, "", "10 by default"),
    "newton_tol_mm": _r(1e-12, 1e-2, "mm", "position correction per step; 1e-3 by default"),
    "refactor_cg_iterations": _r(1, 1e5, "", "4 by default"),
    "newton_tol_dt_s": _r(1e-6, 1, "s", "5e-4 by default"),
    "max_penetration_mm": _r(0, 50, "mm", "2 by default", lo_open=True),
    "max_speed_mm_s": _r(0, 1e8, "mm/s", "tongue speeds are below 1e3; 1e4 by default",
                         lo_open=True),
}


def check_param_range(name: str, value, allowed: ParamRange) -> float:
    """A parameter's value checked against its range.

    Parameters
    ----------
    name : str
        The parameter's name, for the error message.
    value : float
        The value as given.
    allowed : ParamRange
        Its range.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    tongue_ti.errors.InputError
        When ``value`` is not a finite number or lies outside ``allowed`` (the message names
        ``name``, the value and the range).
    """
    from ..errors import InputError, check_real

    x = check_real(name, value, str(allowed))
    if not allowed.contains(x):
        raise InputError(name, value, str(allowed), "is out of range")
    return x


@dataclass(frozen=True)
class ModelParams:
    """Physical and numerical parameters of the tongue model (frozen; change with :meth:`replace`
    or :meth:`TongueModel.with_params`).

    Every field has a default (the shipped model) and every numeric one a range,
    :data:`PARAM_RANGES`; a value of the wrong kind, out of its range or not among a choice's
    values raises on construction (:class:`tongue_ti.errors.InputError`, ``ValueError``).
    The reasons behind each default are in the comments of the source and in docs/model.md.

    Attributes
    ----------
    E_passive_pa, E_max_pa : float
        Young's modulus of passive and of fully activated tissue (Pa; paper §2.2.3: 12 250 and
        100 000).
    nu : float
        Poisson's ratio (plane strain; 0.49).
    thickness_mm : float
        Out-of-plane thickness of the midsagittal slice whose stiffness and forces are modelled
        (mm; 0.5).
    density_kg_m3 : float
        Tissue density (kg/m³; 1040).
    inertia_width_mm : float
        Out-of-plane width of the inertia: mass = area × width × density (mm; 35, a whole
        tongue of 100 g).
    rayleigh_alpha_per_s, rayleigh_beta_s : float
        Rayleigh damping C = αM + βK (α in 1/s, 55 by the damping rule of :mod:`tongue_ti.engine.modes`;
        β in s, 2e-4).
    floor_stiffness_n_per_mm : float
        Stiffness of the one-sided mouth-floor support (N/mm; 25).
    jaw_carries : str
        What a jaw rotation carries (:mod:`tongue_ti.model.jaw`): "tongue" (default,
        SPEECHart's: every support of the tongue, the hyoid's included, turns with the jaw) or
        "mandible" (only the mandible's own: the insertion, the front supports and the front
        of the mouth floor; the hyoid stays unless moved itself).
    formulation : str
        "corotational" (large rotations; default) or "linear" (small strain).
    volumetric_energy : str
        "log_barrier" (default; unbounded as an element collapses) or "quadratic".
    c_per_mm : float
        Slope of the exponential force–length law (1/mm; 0.112).
    mu_reflex_s : float
        Reflex damping μ: activation A = l − λ + μ·dl/dt (s; 0.01).
    activation_onset_mm : float
        Recruitment ramp δ of the activation (mm; 0.5; 0 is the sharp λ model).
    rho_n_per_mm2, force_cap_n_per_mm2 : float
        Force capacity ρ and maximal force of a muscle per mm² of cross-section (N/mm²).
    F_sat_n : tuple of float
        Force at which each muscle's modulus reaches ``E_max_pa`` (N; GGp, GGa, HG, STY, SL,
        IL, VERT).
    stiffening_exponent : float
        p of the activation stiffening E = E_p + (E_max − E_p)·min(1, F/F_sat)^p (2/3).
    contact_alpha, contact_mu, contact_n : float
        The contact law of paper eq. 1, F = p^n (α + μ ṗ) (N, mm, s; 60, 0.5, 0.8).
    dt_s : float
        The integration time step (s; 5e-4), within :data:`DT_RANGE_S`.
    cg_tol : float
        Relative residual of each CG solve (1e-3).
    max_cg_iterations : int
        CG iterations per solve at most (400).
    preconditioner : str
        "band" (banded Cholesky with a low-rank correction; default) or "jacobi".
    refactor_cg_iterations : int
        The band factor is rebuilt when a solve with an older one needs more iterations (4).
    chord_check : bool
        Try the preconditioner's estimate of a Newton correction before a full solve (True).
    integrator : str
        "bdf2" (second order; default) or "backward_euler".
    step_solver : str
        How each implicit step is solved (called ``time_step`` before 0.2, a name that still
        works with a DeprecationWarning): "incremental_potential" (each step minimises its
        incremental potential by Newton with a line search; default) or "newton" (the undamped
        Newton iteration of the force balance).
    newton_iterations : int
        Newton iterations of a step at most (10; 1 is the linearly implicit step).
    newton_tol_mm : float
        A step has converged when its position correction is below this (mm; 1e-3) ...
    newton_tol_dt_s : float
        ... for steps of this length (s; 5e-4); shorter steps scale it by dt / this.
    max_penetration_mm : float
        A run whose palate penetration exceeds this stops with an error (mm; 2).
    max_speed_mm_s : float
        A run where a node ends a step faster than this stops with an error (mm/s; 1e4).
    """

    E_passive_pa: float = 12250.0  # paper §2.2.3
    E_max_pa: float = 100000.0  # paper §2.2.3
    nu: float = 0.49  # quasi-incompressible tissue (plane strain)
    # out-of-plane thickness of the midsagittal slice.  Every force of the model is per slice, so
    # the force parameters below that scale with it (ρ, the force cap, the floor stiffness) are
    # those of a 1 mm slice times 0.5.  The paper's own numbers (F_sat, contact α = 60, the
    # 0.5–1.5 N band) belong to the paper's slice, whose forces this one reproduces: they do not
    # scale.  0.5 mm puts the main muscles' speech forces in the paper's 0.5–1.5 N band
    # (GGp 1.00–1.23 N, STY 0.69–0.76 N in [aka], [uku], [iki], [ika]; 1 mm needed 3.6–5.5 N and
    # 2.3 N, and saturated the moduli) (research/model_research.md, S5)
    thickness_mm: float = 0.5
    density_kg_m3: float = 1040.0  # soft tissue, 1000-1050 kg/m^3
    # the inertia's effective out-of-plane width: the mass is area × width × density, that of a
    # whole tongue, since the muscle forces (0.5–1.5 N) are whole-muscle forces.  35 mm gives
    # 100 g for the default tongue's 2 746 mm² (SPEECHart assumes 150 g per 35 mm of width; adult
    # tongues weigh 70–150 g; docs/model.md, Mass and damping).  The stiffness and the forces keep
    # the 0.5 mm slice of ``thickness_mm``
    inertia_width_mm: float = 35.0
    # Rayleigh damping C = αM + βK, besides the muscles' reflex damping (mu_reflex_s) and the
    # contact's μ_c·ṗ.  α by the stated rule (docs/model.md, Mass and damping; chosen before any
    # VCV was run with it): the lowest damped mode of every target posture (the vowels free, both
    # [k] with the palate, muscles and contact active) has ζ ≥ 0.7, from the model's own M, C and
    # tangent K (tongue_ti.engine.modes).  The reflex cannot supply it: it acts through active fibres,
    # and the vowels' muscles pull little; β would have to be ≈ 0.03 s, which overdamps every
    # mode above 2/β = 67 rad/s (each shape change of the tissue lagging by β = 30 ms).  α is
    # mass-proportional, like SPEECHart's uniform nodal friction (α = 36.75 1/s).
    # The smallest α meeting the rule on the shipped targets (main 278f8ce): 47.5 1/s
    # (k_front's lowest mode, 36 rad/s, sets it; 43.1 on the targets before them); 55 gives
    # ζ ≥ 0.81 (k_front 0.81, k_back 0.84, the vowels' lowest modes overdamped); was 15 (the
    # relaxed tongue's lowest mode critically damped; k_front then had ζ 0.24).  Rerun
    # modes.smallest_alpha_for_rule when the targets change (research/s19_damping_rule.py)
    rayleigh_alpha_per_s: float = 55.0  # mass-proportional damping
    rayleigh_beta_s: float = 2.0e-4  # stiffness-proportional damping
    floor_stiffness_n_per_mm: float = 25.0  # one-sided mouth-floor support (penalty; 50 per mm of thickness)
    # what a prescribed jaw rotation carries (tongue_ti.model.jaw): "tongue", every support of
    # the tongue (SPEECHart turns the tongue's whole rest shape, its fixed node at the hyoid
    # included, with the jaw: udot3_adapt_jaw.m), or "mandible", only its own attachments (the
    # hyoid stays unless moved itself: the insertion swinging back then crowds the root against
    # the hyoid, and a [aka] with the jaw closing 4° -> 2° in its 30 ms transition folds the
    # mesh there; docs/model.md, Jaw and hyoid)
    jaw_carries: str = "tongue"
    formulation: str = "corotational"  # or "linear" (strict small strain)
    # the volumetric energy per unit E·k_v: "log_barrier" J − 1 − ln J (unbounded as det F → 0,
    # ½(J − 1)² to second order) or "quadratic" ½(J − 1)² (finite at J = 0: an element can
    # invert; the default with the "newton" time step, before the incremental potential); the
    # linear formulation always uses the quadratic one
    volumetric_energy: str = "log_barrier"
    # muscles (Feldman λ model, design §3); order of tuples: GGp, GGa, HG, STY, SL, IL, VERT
    c_per_mm: float = 0.112  # exponential force-length slope (Laboissière et al. 1996)
    mu_reflex_s: float = 0.01  # reflex damping: activation uses l − λ + μ·dl/dt
    # recruitment ramp δ (mm): the force grows as exp(c·s(A)) − 1 with s = A²/2δ for A < δ and
    # A − δ/2 beyond, a C¹ onset instead of the kink of [A]⁺ (0 = the sharp λ model), so that
    # Newton does not cycle on a fibre that sits at its threshold (research/model_research.md, S3)
    activation_onset_mm: float = 0.5
    # force capacity ρ per mm² of muscle cross-section (calibrated: 0.01 for a 1 mm slice)
    rho_n_per_mm2: float = 0.005
    force_cap_n_per_mm2: float = 0.11  # maximal muscle stress: cap of each muscle's force (0.22 per mm of thickness)
    # force at which E reaches E_max: GGp 2.8 N and HG 0.8 N from the paper (§2.2.3).  The paper
    # gives no value for GGa and STY; they take GGp's 2.8 N, the value for which the law below
    # puts 0.5–1.5 N at 40–70 kPa, the paper's band for speech forces (with 2 N, chosen for the
    # old linear law, STY passed 75 kPa from 1.21 N; research S13).  Cross-sections cannot set them:
    # the paper's HG, the largest, saturates first.  The thin intrinsic muscles 1 N
    F_sat_n: tuple = (2.8, 2.8, 0.8, 2.8, 1.0, 1.0, 1.0)
    # activation stiffening E = E_passive + (E_max − E_passive)·min(1, F/F_sat)^p.  The original
    # linear law (docs/model.md, Activation stiffening) (p = 1) cannot hold the paper's three statements together (§2.2.3: E_max at
    # 2.8 N for GGp, 40–75 kPa at 0.5–1.5 N): it gives GGp 28 kPa at 0.5 N.  p is fitted to the
    # band's low end, GGp 40 kPa at 0.5 N (p ≤ ln(27.75/87.75)/ln(0.5/2.8) = 0.668), and the high
    # end checks it: 70 kPa at 1.5 N.  Any p in [0.537, 0.668] meets both ends (research S13)
    stiffening_exponent: float = 2.0 / 3.0
    # tongue-palate contact, paper eq. 1 (N, mm, s)
    contact_alpha: float = 60.0
    contact_mu: float = 0.5
    contact_n: float = 0.8
    # integration
    dt_s: float = 0.5e-3  # time step of the implicit integrator
    # relative residual of each CG solve: an inexact Newton step (the iterations go on until
    # the position correction is below newton_tol_mm), 1e-3 keeps [aka], [uku], [iki], [ika]
    # within 0.004 mm of a tight run (cg_tol 1e-10, newton_tol_mm 1e-7); the last Newton
    # iteration allowed is solved to min(cg_tol, 1e-6)
    cg_tol: float = 1e-3
    max_cg_iterations: int = 400
    # CG preconditioner: "band" = banded Cholesky of the step's Jacobian (kernels/band.py),
    # refactored when a solve with an older factor needs more than refactor_cg_iterations;
    # "jacobi" = the diagonal (slower, kept for comparison)
    preconditioner: str = "band"
    refactor_cg_iterations: int = 4
    # estimate a Newton correction as P⁻¹(−G) first (one preconditioner application): after a
    # solve, when below newton_tol_mm apply it and stop instead of solving again; on a step's
    # first solve, when below a tenth of it (a quiet step: no CG iteration)
    chord_check: bool = True
    # "bdf2" (second order, backward Euler on a run's first step: halving dt from 0.5 ms moves
    # [aka]'s tracked nodes by 0.007 mm) or "backward_euler" (first order: 0.06 mm)
    integrator: str = "bdf2"
    # "incremental_potential": each implicit step minimises its incremental potential (inertia,
    # tissue, floor, muscle and contact potentials, damping as dissipation) by Newton with a
    # back-tracking (Armijo) line search that accepts only iterates lowering it and folding no
    # element, splitting the step when no step along the Newton direction does or when its
    # iterations do not converge; "newton": the undamped Newton iterations of the force balance
    # (the default before the incremental potential; they diverge under strong commands,
    # research/model_research.md S11, S15)
    step_solver: str = "incremental_potential"
    # Newton iterations of each backward-Euler step at most (1 = linearly implicit); they stop
    # when the position correction is below newton_tol_mm (the [aka] trajectory is then within
    # 0.004 mm of a converged run, tests/test_band.py)
    newton_iterations: int = 10
    newton_tol_mm: float = 1e-3
    # newton_tol_mm holds for steps of this length; shorter steps use newton_tol_mm × dt / this
    # (a per-step error ∝ dt keeps what a run accumulates over T/dt steps independent of dt;
    # with a fixed tolerance, [uku] at dt = 0.125 ms once ended 0.12 mm from the converged run;
    # research/model_research.md S9)
    newton_tol_dt_s: float = 0.5e-3
    max_penetration_mm: float = 2.0  # a run whose penetration exceeds this stops with an error
    # a run stops with an error when a node ends a step faster than this: tongue speeds are
    # below 1 m/s, a diverged Newton step gives 10^5-10^6 mm/s (research/model_research.md S11)
    max_speed_mm_s: float = 1.0e4

    def __post_init__(self):
        import numbers
        from dataclasses import fields

        from ..errors import InputError, InputTypeError, check_bool, check_real

        # every parameter's kind first: '0.0005' or True where a number belongs is refused
        for f in fields(self):
            value, default = getattr(self, f.name), f.default
            if isinstance(default, bool):
                check_bool(f.name, value)
            elif isinstance(default, int):
                allowed = f"a whole number in {PARAM_RANGES[f.name]}"
                if (isinstance(value, bool)
                        or not float(check_real(f.name, value, allowed)).is_integer()):
                    raise InputTypeError(f.name, value, allowed, "is not a whole number")
            elif isinstance(default, float) and (isinstance(value, bool)
                                                 or not isinstance(value, numbers.Real)):
                raise InputTypeError(f.name, value, "a number",
                                     f"is a {type(value).__name__}, not a number")
        # every number finite and in its range (PARAM_RANGES): the Python API, the study files
        # and the CLI's --set all come through here
        if not isinstance(self.F_sat_n, (tuple, list)) or len(self.F_sat_n) != 7:
            raise ValueError("F_sat_n must hold 7 positive forces "
                             "(GGp, GGa, HG, STY, SL, IL, VERT)")
        for name, allowed in PARAM_RANGES.items():
            values = getattr(self, name)
            if name == "F_sat_n":
                for muscle, value in zip(("GGp", "GGa", "HG", "STY", "SL", "IL", "VERT"), values):
                    check_param_range(f"F_sat_n[{muscle}]", value, allowed)
            else:
                check_param_range(name, values, allowed)
        if not self.E_max_pa > self.E_passive_pa:
            raise InputError("E_max_pa", self.E_max_pa, f"a modulus above E_passive_pa = "
                             f"{self.E_passive_pa:g} Pa (activation stiffens the tissue)",
                             "is out of range")
        if self.integrator not in ("backward_euler", "bdf2"):
            raise ValueError(
                f"integrator={self.integrator!r}: allowed values are 'backward_euler', 'bdf2'")
        if self.preconditioner not in ("band", "jacobi"):
            raise ValueError(
                f"preconditioner={self.preconditioner!r}: allowed values are 'band', 'jacobi'")
        if self.volumetric_energy not in ("log_barrier", "quadratic"):
            raise ValueError(f"volumetric_energy={self.volumetric_energy!r}: allowed values are "
                             "'log_barrier', 'quadratic'")
        if self.step_solver not in ("incremental_potential", "newton"):
            raise ValueError(f"step_solver={self.step_solver!r}: allowed values are "
                             "'incremental_potential', 'newton'")
        if self.jaw_carries not in ("mandible", "tongue"):
            raise ValueError(f"jaw_carries={self.jaw_carries!r}: allowed values are "
                             "'mandible', 'tongue'")
        if self.formulation not in ("corotational", "linear"):
            raise ValueError(
                f"formulation={self.formulation!r}: allowed values are 'corotational', 'linear'"
            )

    def replace(self, **changes) -> "ModelParams":
        """A copy with some fields changed.

        Parameters
        ----------
        **changes
            Field names and their new values.

        Returns
        -------
        ModelParams
            The new parameters, checked as on construction.

        Raises
        ------
        tongue_ti.errors.UnknownNameError
            When a name is not a field (the message lists the fields).
        """
        changes = renamed_params(changes)
        unknown = sorted(set(changes) - set(self.__dataclass_fields__))
        if unknown:
            from ..errors import UnknownNameError

            raise UnknownNameError("model parameter", unknown[0] if len(unknown) == 1 else unknown,
                                   ", ".join(sorted(self.__dataclass_fields__)),
                                   "is not a model parameter")
        return replace(self, **changes)


# model parameters renamed since 0.1: old name → new name (the old one works for one release)
RENAMED_PARAMS = {"time_step": "step_solver"}


def renamed_params(changes: dict) -> dict:
    """``changes`` with the old names of :data:`RENAMED_PARAMS` replaced by the new ones, with a
    DeprecationWarning for each (a name given in both forms keeps the new one's value)."""
    old = [k for k in changes if k in RENAMED_PARAMS]
    if not old:
        return changes
    import warnings

    out = dict(changes)
    for k in old:
        warnings.warn(f"model parameter {k!r} is now {RENAMED_PARAMS[k]!r}; the old name goes in "
                      "the next release", DeprecationWarning, stacklevel=3)
        value = out.pop(k)
        out.setdefault(RENAMED_PARAMS[k], value)
    return out


def params_dict(params) -> dict:
    """ModelParams as a JSON-able dict (a run's ``config["params"]``, the equilibrium cache key)."""
    d = asdict(params)
    d["F_sat_n"] = list(d["F_sat_n"])
    return d


@dataclass(frozen=True)
class TongueModel:
    """A tongue: rest mesh, vocal-tract contours, muscle layout and parameters (frozen).

    Build the shipped tongue with :meth:`default` and a SPEECHart speaker's with
    :meth:`from_speechart`; :meth:`with_params` changes parameters.

    Attributes
    ----------
    mesh : tongue_ti.model.geometry.Mesh
        The rest mesh: 221 nodes (mm) as 17 columns × 13 rows, node id 13·column + row, and 192
        quads.
    vocal_tract : tongue_ti.model.geometry.VocalTract
        The contours: hard palate and velum (the contact surface), pharyngeal wall and others
        (mm).
    muscles : tongue_ti.model.muscles.MuscleLayout
        The seven muscles' macro-fibres, element sets and rest lengths.
    params : ModelParams
        Physical and numerical parameters.
    source : str or None
        The SPEECHart file the tongue was read from; None for the default tongue.
    """

    mesh: geometry.Mesh
    vocal_tract: geometry.VocalTract
    muscles: muscles.MuscleLayout
    params: ModelParams = field(default_factory=ModelParams)
    # the SPEECHart file a speaker's tongue was read from (None: the default tongue)
    source: str | None = field(default=None, compare=False)

    @property
    def tracked_nodes(self):
        """The four dorsal nodes of Figures 6–9, front to back (node 1 … node 4)."""
        return tuple(self.mesh.node_id(c, 12) for c in TRACKED_COLUMNS)

    @property
    def mass_g(self):
        """Total mass of the tongue (g): its area × ``inertia_width_mm`` × density."""
        from ..kernels.problem import prepare_mesh

        p = self.params
        m = prepare_mesh(self.mesh.nodes, self.mesh.quads, p.nu, p.thickness_mm,
                         density_kg_m3=p.density_kg_m3, inertia_width_mm=p.inertia_width_mm).mass
        return float(m.sum()) * 1e6  # N·s²/mm → g

    def rho_n(self):
        """Force capacity ρ (N) of each muscle, GGp … VERT."""
        from .muscles import MUSCLES

        return tuple(self.params.rho_n_per_mm2 * self.muscles.cross_section_mm2[m] for m in MUSCLES)

    def force_cap_n(self):
        """Maximal force (N) of each muscle, GGp … VERT: ``force_cap_n_per_mm2`` × its
        cross-section."""
        from .muscles import MUSCLES

        return tuple(self.params.force_cap_n_per_mm2 * self.muscles.cross_section_mm2[m]
                     for m in MUSCLES)

    @staticmethod
    def default() -> "TongueModel":
        """The shipped tongue with the default :class:`ModelParams` (built once, then shared:
        it is immutable)."""
        return _default_model()

    @staticmethod
    def from_speechart(path, params: ModelParams | None = None) -> "TongueModel":
        """A speaker's tongue from a SPEECHart model file.

        Its mesh (the file's node order is this one's, node id 13·column + row), its vocal
        tract (palate = ``upperIncisorPalate`` from the incisor edge + ``velum``, front to
        back) and the shipped muscle layout by node index with its bony origins at the
        speaker's landmarks (styloid = ``xyStyloidProcess``, hyoid_HG = ``xyHyoB``, hyoid_IL =
        ``xyHyoA``); the reader is :mod:`tongue_ti.model.speechart`.

        Parameters
        ----------
        path : str or pathlib.Path
            A SPEECHart ``*_model.xml`` file (see :func:`tongue_ti.studies.speakers.speaker_files`).
        params : ModelParams, optional
            The parameters (default: ``ModelParams()``).

        Returns
        -------
        TongueModel
            The speaker's tongue, ``source`` the file's absolute path.

        Raises
        ------
        tongue_ti.model.speechart.SpeechartError
            When the file is not such a model (the message names the file and the field).
        """
        from . import muscles, speechart

        mesh, vocal_tract, bony = speechart.load_speechart(path)
        layout = muscles.load_layout(mesh, bony_points=bony)
        empty = [m for m in muscles.MUSCLES if len(layout.elements[m]) == 0]
        if empty:
            raise speechart.SpeechartError(path, "modelData/tongue/xVal, yVal",
                                           f"leaves muscle(s) {empty} without elements")
        return TongueModel(mesh=mesh, vocal_tract=vocal_tract, muscles=layout,
                           params=params if params is not None else ModelParams(),
                           source=str(Path(path).resolve()))

    def with_params(self, **changes) -> "TongueModel":
        """The same tongue with some parameters changed.

        Parameters
        ----------
        **changes
            :class:`ModelParams` field names and their new values.

        Returns
        -------
        TongueModel
            A new model; this one is unchanged.

        Raises
        ------
        tongue_ti.errors.UnknownNameError
            When a name is not a :class:`ModelParams` field.
        """
        return replace(self, params=self.params.replace(**changes))


@lru_cache(maxsize=1)
def _default_model() -> TongueModel:
    from . import geometry, muscles

    mesh, vocal_tract = geometry.load_default_geometry()
    return TongueModel(mesh=mesh, vocal_tract=vocal_tract, muscles=muscles.load_layout(mesh))
