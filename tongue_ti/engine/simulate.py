"""The public API: :class:`RunSpec`, :func:`simulate`, :func:`simulate_batch`,
:func:`equilibrium` and :func:`equilibria`.

They build λ schedules from targets and sequence strings (``tongue_ti.model.control``), run them on
the engine (:class:`~tongue_ti.engine.Simulator`, re-exported here with its errors) and read
the records back as ``SimulationResult`` (:meth:`~tongue_ti.engine.Simulator.result`).
Settled postures are kept in memory and on disk (:mod:`tongue_ti.engine.equilibrium_cache`); how they
settle is :class:`~tongue_ti.engine.SettleSettings`.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np

from . import equilibrium_cache as disk_cache
# the engine's names, re-exported: ``from tongue_ti.engine.simulate import Simulator, ...`` keeps working
from .simulator import (N_MUSCLES, SETTLED, SettleSettings, Simulator,  # noqa: F401
                        SimulationDiverged, SimulationInterrupted, mesh_key, solver_stats)
from ..model.params import DT_RANGE_S, params_dict  # noqa: F401 (DT_RANGE_S: re-exported)
from ..model.muscles import MUSCLES


RECORD_INTERVAL_S = 1e-3
# simulated time per kernel launch, for one simulation (a batch of B: CHUNK_S / B, at least
# MIN_CHUNK_S): a launch costs ~1.4 ms of Python argument passing, and a failed run stops
# inside the kernel anyway, so chunks only bound how long Ctrl-C waits
CHUNK_S = 0.5
MIN_CHUNK_S = 0.1
# how equilibria settle (the disk cache's key holds its time step and tolerance)
SETTLE = SettleSettings()
EQUILIBRIUM_DT_S = SETTLE.dt_s
EQUILIBRIUM_TOL_MM_S = SETTLE.tol_mm_s
_equilibrium_cache: dict = {}


@dataclass(frozen=True)
class Equilibrium:
    """A settled posture: nodes (221, 2) mm, muscle forces (7,) N, moduli (192,) Pa, the time it
    took to settle (s) and the largest remaining nodal speed (mm/s)."""

    target: str
    lambda_mm: np.ndarray
    nodes_mm: np.ndarray
    muscle_force_n: np.ndarray
    youngs_modulus_pa: np.ndarray
    penetration_mm: np.ndarray
    settle_time_s: float
    residual_speed_mm_s: float
    palate: bool


def _model_with(model, overrides):
    from ..errors import InputTypeError
    from ..model.params import TongueModel

    model = model or TongueModel.default()
    if not isinstance(model, TongueModel):
        raise InputTypeError("model", model, "None or a tongue_ti.TongueModel",
                             f"is a {type(model).__name__}")
    return model.with_params(**overrides) if overrides else model


def check_dt(dt_s) -> float:
    """The time step, checked as ModelParams checks its ``dt_s`` (:data:`DT_RANGE_S`).

    Parameters
    ----------
    dt_s : float
        The time step (s).

    Returns
    -------
    float
        ``dt_s``.

    Raises
    ------
    InputError
        When it lies outside :data:`DT_RANGE_S`; an InputTypeError when it is not a number.
    """
    from ..model.params import PARAM_RANGES, check_param_range

    return check_param_range("dt_s", dt_s, PARAM_RANGES["dt_s"])  # (ModelParams' own check)


def equilibria(lambdas_mm, *, palate=True, model=None, names=None, models=None,
               raise_on_failure=True, motions=None):
    """Settled postures of several λ vectors at once, in one batch.

    Each posture is settled from rest with :data:`SETTLE` (:class:`SettleSettings`) and kept
    in memory and on disk; a posture settled before is read back, not settled again.

    Parameters
    ----------
    lambdas_mm : array_like, shape (K, 7) or (7,)
        The commands (mm), one row per posture.
    palate : bool
        Settle with the palate (True) or without it.
    model : TongueModel, optional
        The tongue (default :meth:`TongueModel.default`).
    names : list of str, optional
        Each posture's ``target`` name (default ``""``).
    models : list of TongueModel, optional
        One model per posture (same mesh; default ``model`` for all).
    raise_on_failure : bool
        False: a failed settle gives its :class:`SimulationDiverged` in its place.
    motions : list, optional
        Per posture, the jaw and hyoid it settles with: (jaw_deg, hyoid_dx_mm, hyoid_dy_mm)
        held (ramped from rest with the command), or None (at rest: the default).

    Returns
    -------
    list of Equilibrium
        One per row of ``lambdas_mm``, in order (or a SimulationDiverged in a failed one's
        place with ``raise_on_failure=False``).

    Raises
    ------
    SimulationDiverged
        When a settle fails and ``raise_on_failure`` is True.
    """
    from ..model.jaw import jaw_rig
    from ..model.params import TongueModel
    from .motion import motion_key

    model = model or TongueModel.default()
    lambdas_mm = np.atleast_2d(np.asarray(lambdas_mm, float))
    models = models or [model] * len(lambdas_mm)
    names = names or [""] * len(lambdas_mm)
    motions = list(motions) if motions is not None else [None] * len(lambdas_mm)
    out = [None] * len(lambdas_mm)
    todo = []
    settle = SETTLE.cache_key()  # (dt, tol): what the disk cache's key holds of the settle
    for i, (lam, m) in enumerate(zip(lambdas_mm, models)):
        moved = motion_key(motions[i], jaw_rig(m)) if motions[i] is not None else None
        key = (tuple(np.round(lam, 9)), m.params, bool(palate), id(m.mesh), id(m.muscles))
        key += (moved,) if moved else ()  # (the keys of the postures at rest as they were)
        if key not in _equilibrium_cache:
            disk = disk_cache.load(lam, m, palate, settle, motion=moved)
            if disk is not None:
                _equilibrium_cache[key] = Equilibrium(target="", **disk)
        if key in _equilibrium_cache:
            out[i] = replace(_equilibrium_cache[key], target=names[i])
        else:
            todo.append((i, key, moved))
    # the postures with the jaw or hyoid moved settle apart (the kernel instance with moving
    # bony points; one rig a batch), so that a posture does not depend on the others of its batch
    groups: dict = {}
    for t in todo:
        groups.setdefault((bool(t[2]), models[t[0]].params.jaw_carries), []).append(t)
    for group in groups.values():
        _settle(group, lambdas_mm, models[group[0][0]], models, names, motions, palate, settle,
                raise_on_failure, out)
    return out


def _settle(todo, lambdas_mm, model, models, names, motions, palate, settle, raise_on_failure,
            out):
    """Settle the postures ``todo`` [(index, memory key, motion key)] in one batch into
    ``out`` and the caches (:func:`equilibria`)."""
    if todo:
        sim = Simulator(model, batch=len(todo), palate=palate,
                        models=[models[i] for i, *_ in todo])
        lam = np.array([lambdas_mm[i] for i, *_ in todo])
        moving = [motions[i] for i, *_ in todo]
        t, speed = sim.settle(lam, SETTLE, raise_on_failure=raise_on_failure,
                              motions=moving if any(m is not None for m in moving) else None)
        # a failure is named by its place in the caller's list, not in this batch
        failed = sim.failures(SETTLE.dt_s, labels=[
            f"settle {i}" + (f" [{names[i]}]" if names[i] else "") for i, *_ in todo])
        for j, (i, key, moved) in enumerate(todo):
            if j in failed:
                out[i] = failed[j]
                continue
            eq = Equilibrium(target=names[i], lambda_mm=lam[j].copy(), nodes_mm=sim.state.x[j].copy(),
                             muscle_force_n=sim.state.mforce[j].copy(),
                             youngs_modulus_pa=sim.state.E[j].copy(),
                             penetration_mm=sim.penetration_mm(j),
                             settle_time_s=float(t[j]), residual_speed_mm_s=float(speed[j]),
                             palate=bool(palate))
            _equilibrium_cache[key] = eq
            disk_cache.save(eq, models[i], palate, settle, motion=moved)
            out[i] = eq




def equilibrium(target, palate=True, *, model=None, targets=None, jaw_deg=None, hyoid_mm=None,
                **overrides) -> Equilibrium:
    """The settled posture of a target.

    Parameters
    ----------
    target : str or array_like, shape (7,)
        A target name (``"a"``, ``"k_back"``, …) or a λ vector (mm).
    palate : bool
        Settle with the palate (True) or without it.
    model : TongueModel, optional
        The tongue (default :meth:`TongueModel.default`).
    targets : dict, optional
        {name: λ} over the shipped targets (a λ vector or {muscle: λ}).
    jaw_deg : float, optional
        The jaw held open by this angle (degrees about the condyle; positive = opening).
    hyoid_mm : float or (float, float), optional
        The hyoid held moved by (dx, dy) mm (a number: dy, positive up).
    **overrides
        :class:`ModelParams` fields.

    Returns
    -------
    Equilibrium
        The settled posture (from the cache when it was settled before, see :func:`equilibria`).

    Raises
    ------
    UnknownNameError
        For an unknown target name or model parameter.
    InputError
        For a λ outside its range, a bad parameter or a ``palate`` that is not a bool.
    SimulationDiverged
        When the settle fails.
    """
    from ..model.control import as_lambda_vector, check_lambda, resolve_targets
    from ..errors import check_bool

    palate = check_bool("palate", palate)
    model = _model_with(model, overrides)
    rest = model.muscles.rest_lambda_mm()
    if isinstance(target, str):
        table = resolve_targets(targets, rest)
        if target not in table:
            from ..errors import UnknownNameError

            raise UnknownNameError("target", target, ", ".join(sorted(table)), "is not a known target")
        lam, name = table[target], target
    else:
        lam, name = check_lambda(as_lambda_vector(target), rest), "custom"
    held = None
    if jaw_deg is not None or hyoid_mm is not None:
        from .motion import held_values

        held = held_values(jaw_deg, hyoid_mm)
    return equilibria([lam], palate=palate, model=model, names=[name],
                      motions=[held] if held else None)[0]



@dataclass(frozen=True)
class RunSpec:
    """One V1-[k]-V2 run of :func:`simulate_batch`: the arguments of :func:`simulate`.

    ``simulate_batch`` also takes a sequence string (``"aka"``: a RunSpec with the defaults)
    or a dict of :func:`simulate` keywords (:meth:`from_any`); nothing is checked before the
    batch runs, and then with the errors :func:`simulate` raises.

    Parameters
    ----------
    sequence : str
        The V1-[k]-V2 sequence, e.g. ``"aka"``.
    dt_s : float, optional
        The time step (s); default the model's ``dt_s``.
    palate : bool
        False removes the palate (Figure 14).
    targets : dict, optional
        {name: λ} over the shipped targets (a λ vector or {muscle: λ} each).
    timing_ms : Timing or dict, optional
        The durations (a :class:`~tongue_ti.model.control.Timing` or a dict of its fields, with the
        short keys ``hold``, ``trans``, ``k_hold``); default Table I.
    model : TongueModel, optional
        The tongue; default the batch's ``model`` (:func:`simulate_batch`), else the default.
    k_target : str, optional
        ``"k_front"`` or ``"k_back"``: the consonant target whatever the vowels.
    jaw_deg, hyoid_mm, lip_protrusion_mm, lip_rotation_deg : optional
        The jaw's rotation about the condyle (degrees, positive = opening), the hyoid's
        offset (dx, dy) mm (a number: dy, positive up), and for drawing only the lips'
        protrusion (mm, forward) and the lower lip's rotation (degrees): each a number, held
        from the start (the start posture settles with it), or {target: value} by target name
        (``"a"``, ``"k_back"``, ``"k"``) or place (``"V1"``, ``"C"``, ``"V2"``), ramped with λ
        between its knots; a target not named is at rest (:mod:`tongue_ti.engine.motion`).
    motion_knots : array_like, optional
        Instead of those: rows (time_s, jaw_deg, hyoid_dx_mm, hyoid_dy_mm[, lip_protrusion_mm,
        lip_rotation_deg]) (SPEECHart plans).
    motion_ramp : {"linear", "cosine"}
        How those move between two knots: linearly, as λ does (default), or along a half
        cosine (SPEECHart's jaw ramp: no jump of velocity at the knots).
    overrides : dict
        :class:`ModelParams` fields over the model's parameters ({name: value}).

    Examples
    --------
    >>> spec = RunSpec("iki", palate=False, overrides={"E_max_pa": 1.2e5})
    >>> spec == RunSpec.from_kwargs("iki", palate=False, E_max_pa=1.2e5)
    True
    >>> simulate_batch([spec, "aka"])  # doctest: +SKIP
    """

    sequence: str
    dt_s: float | None = None
    palate: bool = True
    targets: dict | None = None
    timing_ms: Any = None
    model: Any = None
    k_target: str | None = None
    jaw_deg: Any = None
    hyoid_mm: Any = None
    lip_protrusion_mm: Any = None
    lip_rotation_deg: Any = None
    motion_knots: Any = None
    motion_ramp: str = "linear"
    overrides: dict = field(default_factory=dict)

    @classmethod
    def keywords(cls) -> tuple:
        """The names of :func:`simulate`'s keywords a spec holds as fields (not ``overrides``)."""
        return tuple(f.name for f in fields(cls) if f.name not in ("sequence", "overrides"))

    @classmethod
    def from_kwargs(cls, sequence, **kwargs) -> "RunSpec":
        """The spec of ``simulate(sequence, **kwargs)``.

        Parameters
        ----------
        sequence : str
            The V1-[k]-V2 sequence.
        **kwargs
            :func:`simulate` keywords; any other name is a :class:`ModelParams` field, kept in
            ``overrides`` (in the order given).

        Returns
        -------
        RunSpec
        """
        known = {k: kwargs.pop(k) for k in cls.keywords() if k in kwargs}
        return cls(sequence, **known, overrides=kwargs)

    @classmethod
    def from_any(cls, spec) -> "RunSpec":
        """A spec of :func:`simulate_batch` as a RunSpec.

        Parameters
        ----------
        spec : RunSpec, str or dict
            A RunSpec (returned as it is), a sequence string or a dict of :func:`simulate`
            keyword arguments with a ``"sequence"`` key (:meth:`from_kwargs`).

        Returns
        -------
        RunSpec

        Raises
        ------
        UnknownNameError
            For a dict without a ``"sequence"`` key.
        TypeError
            For anything else.
        """
        if isinstance(spec, cls):
            return spec
        if isinstance(spec, str):
            return cls(spec)
        if isinstance(spec, dict):
            if "sequence" not in spec:
                from ..errors import UnknownNameError

                raise UnknownNameError("spec", spec, "a dict with a 'sequence' key and simulate() "
                                       "keywords", "has no 'sequence' key")
            kw = dict(spec)
            return cls.from_kwargs(kw.pop("sequence"), **kw)
        raise TypeError(f"a batch spec is a sequence string, a dict or a RunSpec, got "
                        f"{type(spec).__name__}")

    def as_kwargs(self) -> dict:
        """The keyword arguments of :func:`simulate` (``sequence`` included) this spec holds.

        Returns
        -------
        dict
            ``sequence``, the other fields but ``overrides``, then the overrides;
            ``RunSpec.from_any(spec.as_kwargs())`` equals ``spec``.
        """
        return {"sequence": self.sequence, **{k: getattr(self, k) for k in self.keywords()},
                **self.overrides}


def simulate(sequence, *, dt_s=None, palate=True, targets=None, timing_ms=None, model=None,
             k_target=None, jaw_deg=None, hyoid_mm=None, lip_protrusion_mm=None,
             lip_rotation_deg=None, motion_knots=None, motion_ramp="linear", **overrides):
    """Simulate one V1-[k]-V2 sequence from the settled V1 posture.

    The run is :func:`simulate_batch` of one :class:`RunSpec`.

    Parameters
    ----------
    sequence : str
        The V1-[k]-V2 sequence, e.g. ``"aka"``.
    dt_s : float, optional
        The time step (s); default ``model.params.dt_s``.
    palate : bool
        False removes the palate (Figure 14).
    targets : dict, optional
        {name: λ} over the shipped targets (a λ vector or {muscle: λ} each).
    timing_ms : Timing or dict, optional
        A :class:`~tongue_ti.model.control.Timing` or a dict of its fields; default Table I.
    model : TongueModel, optional
        The tongue (default :meth:`TongueModel.default`).
    k_target : str, optional
        Forces ``"k_front"`` or ``"k_back"``.
    jaw_deg, hyoid_mm, lip_protrusion_mm, lip_rotation_deg, motion_knots, motion_ramp : optional
        The jaw and hyoid motion (and the lips, drawn only): see :class:`RunSpec`; e.g.
        ``jaw_deg=10`` (held open 10°) or ``jaw_deg={"a": 6, "k": 3}``.
    **overrides
        :class:`ModelParams` fields.

    Returns
    -------
    SimulationResult
        The records at 1 ms (``RECORD_INTERVAL_S``), the effective settings in ``config`` and
        the solver's counts and the mesh quality in ``stats``.

    Raises
    ------
    InputError
        For a bad input (sequence, timing, target λ, parameter, time step), before anything
        runs; an :class:`~tongue_ti.errors.UnknownNameError` for an unknown name.
    SimulationDiverged
        When the run (or the settle of its start posture) fails.
    SimulationInterrupted
        On Ctrl-C, with the records computed before it.
    """
    return simulate_batch([RunSpec(sequence, dt_s=dt_s, palate=palate, targets=targets,
                                   timing_ms=timing_ms, model=model, k_target=k_target,
                                   jaw_deg=jaw_deg, hyoid_mm=hyoid_mm,
                                   lip_protrusion_mm=lip_protrusion_mm,
                                   lip_rotation_deg=lip_rotation_deg, motion_knots=motion_knots,
                                   motion_ramp=motion_ramp, overrides=overrides)])[0]


MAX_RECORD_BYTES = 4 * 2 ** 30  # a batch's recorded states, allocated before it runs


def _check_record_size(batch, n_records, model, t_end_s):
    from ..errors import InputError

    mesh = model.mesh
    per_record = 8 * (2 * mesh.n_nodes + N_MUSCLES + 2 * mesh.n_nodes + mesh.n_elements + 1)
    need = batch * n_records * per_record
    if need > MAX_RECORD_BYTES:
        raise InputError("timing_ms (total duration)", round(1e3 * t_end_s, 3),
                         f"runs whose records fit in {MAX_RECORD_BYTES / 2 ** 30:g} GiB (here "
                         f"about {MAX_RECORD_BYTES / (per_record * batch) * RECORD_INTERVAL_S:.0f}"
                         f" s per run for a batch of {batch})",
                         f"would record {need / 2 ** 30:.1f} GiB")


@dataclass(frozen=True)
class _Run:
    """A RunSpec checked and resolved: its model, time step, sequence, schedule and targets."""

    model: Any
    dt: float
    palate: bool
    seq: Any
    knots: np.ndarray
    lam: np.ndarray
    timing: Any
    targets: dict
    motion: Any = None  # a motion.Motion, or None: the bones at rest


def _prepared(spec, model):
    """The _Run of ``spec`` (a RunSpec; ``model`` the batch's), checked in simulate()'s order."""
    from ..model.control import Timing, parse_sequence, resolve_targets, sequence_schedule
    from ..errors import check_bool

    m = spec.model or model
    pal = check_bool("palate", spec.palate)
    timing = Timing.from_any(spec.timing_ms)
    m = _model_with(m, spec.overrides)
    dt = check_dt(m.params.dt_s if spec.dt_s is None else spec.dt_s)
    seq = parse_sequence(spec.sequence, spec.k_target)
    table = resolve_targets(spec.targets, m.muscles.rest_lambda_mm())
    knots, lam = sequence_schedule(seq, table, timing)
    return _Run(model=m, dt=dt, palate=pal, seq=seq, knots=knots, lam=lam, timing=timing,
                targets=table, motion=motion_of(spec, seq, knots))


def motion_of(spec, seq, knots):
    """The run's Motion (or None) from its motion fields (motion.sequence_motion, or
    motion.knots_motion of ``motion_knots``)."""
    from .motion import MOTION_KEYS, knots_motion, sequence_motion

    specs = {k: getattr(spec, k) for k in MOTION_KEYS}
    if spec.motion_knots is None:
        return sequence_motion(seq, knots, spec.motion_ramp, **specs)
    given = [k for k, v in specs.items() if v is not None]
    if given:
        from ..errors import InputError

        raise InputError("motion_knots", "…", f"either motion_knots or {', '.join(given)}",
                         "is given with them")
    m = knots_motion(spec.motion_knots, spec.motion_ramp)
    return None if m.is_rest else m


def simulate_batch(specs, *, model=None, on_failure="raise"):
    """Run several simulations in one batched launch.

    Specs that share time step, palate switch, mesh thickness, Poisson ratio, density and
    inertia width run together; each result is the one its run gives alone, bit for bit (a
    shorter run stops at its own end).  Every spec is checked before anything runs.

    Parameters
    ----------
    specs : list of RunSpec, str or dict
        One run each: a :class:`RunSpec`, a sequence string (``"aka"``) or a dict of
        :func:`simulate` keyword arguments (:meth:`RunSpec.from_any`).
    model : TongueModel, optional
        The tongue of the specs that name none (default :meth:`TongueModel.default`).
    on_failure : {"raise", "return"}
        ``"raise"`` stops at the first run that diverges and raises its
        :class:`SimulationDiverged`; ``"return"`` lets the other runs finish and puts the
        :class:`SimulationDiverged` of each failed run in its place (sweeps), its records
        before the failure in ``partial``.

    Returns
    -------
    list of SimulationResult
        One per spec, in order (see :func:`simulate`).

    Raises
    ------
    ValueError
        For an ``on_failure`` other than ``"raise"`` and ``"return"``.
    InputTypeError
        When ``specs`` is a single string, dict or RunSpec rather than a list of them.
    UnknownNameError
        For a dict spec without a ``"sequence"`` key, or an unknown name in a spec.
    TypeError
        For a spec that is no RunSpec, string or dict.
    InputError
        For a spec :func:`simulate` refuses, or a batch whose records would not fit in
        :data:`MAX_RECORD_BYTES`.
    SimulationDiverged
        With ``on_failure="raise"``, for the first run that fails.
    SimulationInterrupted
        On Ctrl-C: ``partial`` holds each run's records computed before it.
    """
    if on_failure not in ("raise", "return"):
        raise ValueError(f"on_failure={on_failure!r}: allowed values are 'raise' and 'return'")
    if isinstance(specs, (str, dict, RunSpec)):
        from ..errors import InputTypeError

        raise InputTypeError("specs", specs, "a list of sequence strings, simulate() keyword "
                             "dicts or RunSpecs, e.g. ['aka', 'iki']",
                             f"is a single {type(specs).__name__}")
    # each spec converted at the door and checked before the next (the first bad one raises)
    prepared = [_prepared(RunSpec.from_any(spec), model) for spec in specs]
    results = [None] * len(prepared)
    groups: dict = {}
    for i, p in enumerate(prepared):
        par = p.model.params
        # (the preconditioner too: a batch with a Jacobi run compiles the kernel instance in
        # which a failed band factor switches its run to Jacobi, which would couple the runs)
        key = (p.dt, p.palate, *mesh_key(par), id(p.model.mesh), par.preconditioner == "jacobi",
               p.motion is not None and p.motion.moves_tongue,  # (the kernel instance)
               par.jaw_carries)  # (the rig: which bone carries the bony points)
        groups.setdefault(key, []).append(i)
    for key, idx in groups.items():  # every group's records fit before anything runs
        t_end = max(_end_s(prepared[i]) for i in idx)
        n_rec = int(round(t_end / key[0])) // max(1, int(round(RECORD_INTERVAL_S / key[0]))) + 1
        _check_record_size(len(idx), n_rec, prepared[idx[0]].model, t_end)
    for key, idx in groups.items():
        dt, pal = key[0], key[1]
        models = [prepared[i].model for i in idx]
        starts = equilibria([prepared[i].lam[0] for i in idx], palate=pal, model=models[0],
                            names=[prepared[i].seq.v1 for i in idx], models=models,
                            raise_on_failure=on_failure == "raise",
                            motions=[prepared[i].motion.start() if prepared[i].motion else None
                                     for i in idx])
        for i, eq in zip(idx, starts):
            if isinstance(eq, SimulationDiverged):  # the V1 posture itself did not settle
                v1 = prepared[i].seq.v1
                results[i] = SimulationDiverged(
                    f"the starting [{v1}] posture of run {i} did not settle: {eq}",
                    reason=f"the starting [{v1}] posture did not settle (settle {eq.reason})")
        keep = [k for k, i in enumerate(idx) if results[i] is None]
        if not keep:
            continue
        idx, starts, models = [idx[k] for k in keep], [starts[k] for k in keep], [models[k] for k in keep]
        # each run stops at its own end (and keeps its own records): a shorter run of the
        # batch is not stepped on to the longest one's end
        ends = np.array([int(round(_end_s(prepared[i]) / dt)) for i in idx])
        n_steps = int(ends.max())
        rec_every = max(1, int(round(RECORD_INTERVAL_S / dt)))
        n_rec = n_steps // rec_every + 1
        sim = Simulator(models[0], batch=len(idx), palate=pal, n_records=n_rec, models=models)
        for b, i in enumerate(idx):
            sim.set_schedule(b, prepared[i].knots, prepared[i].lam)
            sim.set_motion(b, prepared[i].motion)
            sim.set_positions(b, starts[b].nodes_mm)
        chunk_s = max(CHUNK_S / len(idx), MIN_CHUNK_S)
        interrupted = None  # steps done when Ctrl-C came: keep what they computed
        try:
            sim.run(n_steps, dt, rec_every=rec_every, chunk_steps=max(rec_every, int(chunk_s / dt)),
                    raise_on_failure=on_failure == "raise", end_steps=ends)
        except KeyboardInterrupt:
            interrupted = getattr(sim, "steps_done", 0)
        failed = sim.failures(dt, labels=[f"simulation {i}" for i in idx])
        for b, i in enumerate(idx):
            p = prepared[i]
            config = {"sequence": p.seq.text, "k_target": p.seq.consonant_target,
                      "dt_s": dt, "palate": pal, "timing_ms": asdict(p.timing),
                      "targets": {k: v.tolist() for k, v in p.targets.items()},
                      "params": params_dict(p.model.params)}
            if p.model.source:
                config["speaker"] = p.model.source
            # its own records: to its end, its failure or the Ctrl-C
            result = sim.result(b, sequence=p.seq.text, config=config, stats={
                "start_residual_speed_mm_s": starts[b].residual_speed_mm_s})
            stats, t_b = result.stats, result.time_s
            stats.update(_mesh_quality(result.nodes_mm, p.model.mesh, t_b, p.seq.text))
            cut = interrupted is not None and interrupted < ends[b]  # (else it had ended)
            if b in failed:
                stats.update(partial=True, failed_at_s=failed[b].time_s, failure=failed[b].reason)
                failed[b].partial = result
                result = failed[b]
            elif cut:
                stats.update(partial=True, failed_at_s=float(t_b[-1]),
                             failure=f"interrupted (Ctrl-C) at t = {1e3 * t_b[-1]:.0f} ms")
            results[i] = result
        if interrupted is not None:
            raise SimulationInterrupted([r.partial if isinstance(r, SimulationDiverged) else r
                                         for r in results])
    return results



def _end_s(run) -> float:
    """A run's duration (s): its λ knots' end (Table I), or its motion's when that ends later."""
    end = float(run.knots[-1])
    return max(end, float(run.motion.times_s[-1])) if run.motion is not None else end


def _mesh_quality(nodes_series, mesh, time_s, label):
    """The run's smallest Gauss-point det J / rest (geometry.worst_jacobian_ratio) for ``stats``;
    warns when an element folded (≤ 0): the run goes on, but the tissue near it is not
    trustworthy (a fold is not a divergence: the element's area may be intact)."""
    import warnings

    from ..errors import QualityWarning
    from ..model.geometry import worst_jacobian_ratio

    w = worst_jacobian_ratio(nodes_series, mesh)
    t = float(time_s[w["frame"]])
    if w["ratio"] <= 0:
        warnings.warn(f"[{label}] element {w['element']} (column {w['column']}, row {w['row']}) "
                      f"folded at t = {1e3 * t:.1f} ms (Gauss-point det J / rest "
                      f"{w['ratio']:+.2f}, {w['folded_frames']} recorded frames): the results "
                      "near it are not trustworthy", QualityWarning, stacklevel=4)
    return {"worst_jacobian_ratio": w["ratio"], "worst_jacobian_element": w["element"],
            "worst_jacobian_time_s": t}



def single_muscle_equilibria(fraction=0.85, *, model=None, palate=False):
    """Figure 3: the settled tongue with each muscle alone recruited (λ = fraction × rest λ,
    every other muscle silent at 1.1 × rest).  Returns {muscle: Equilibrium}; a muscle whose run
    fails is reported as the exception instead."""
    from ..model.control import SILENT_FRACTION
    from ..model.params import TongueModel

    model = model or TongueModel.default()
    rest = model.muscles.rest_lambda_mm()
    lams = []
    for k in range(N_MUSCLES):
        lam = rest * SILENT_FRACTION
        lam[k] = rest[k] * fraction
        lams.append(lam)
    return dict(zip(MUSCLES, equilibria(lams, palate=palate, model=model, names=list(MUSCLES),
                                        raise_on_failure=False)))
