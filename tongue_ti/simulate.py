"""The public API: :func:`simulate`, :func:`simulate_batch`, :func:`equilibrium` and
:func:`equilibria`.

They build λ schedules from targets and sequence strings (``tongue_ti.control``), run them on
the engine (:class:`~tongue_ti.engine.Simulator`, re-exported here with its errors) and wrap
the records in ``SimulationResult``.  Settled postures are kept in memory and on disk
(:mod:`tongue_ti.equilibrium_cache`).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from . import equilibrium_cache as disk_cache
# the engine's names, re-exported: ``from tongue_ti.simulate import Simulator, ...`` keeps working
from .engine import (N_MUSCLES, SETTLED, Simulator, SimulationDiverged,  # noqa: F401
                     SimulationInterrupted, _full_penetration, _MESH_CACHE,
                     _mesh_arrays, _mesh_key, _palate_distance, solver_stats)
from .model import DT_RANGE_S, _params_dict  # noqa: F401 (DT_RANGE_S: re-exported)
from .muscles import MUSCLES


RECORD_INTERVAL_S = 1e-3
# simulated time per kernel launch, for one simulation (a batch of B: CHUNK_S / B, at least
# MIN_CHUNK_S): a launch costs ~1.4 ms of Python argument passing, and a failed run stops
# inside the kernel anyway, so chunks only bound how long Ctrl-C waits
CHUNK_S = 0.5
MIN_CHUNK_S = 0.1
EQUILIBRIUM_DT_S = 1e-3
EQUILIBRIUM_TOL_MM_S = 0.05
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
    from .errors import InputTypeError
    from .model import TongueModel

    model = model or TongueModel.default()
    if not isinstance(model, TongueModel):
        raise InputTypeError("model", model, "None or a tongue_ti.TongueModel",
                             f"is a {type(model).__name__}")
    return model.with_params(**overrides) if overrides else model


def _check_dt(dt_s):
    from .model import PARAM_RANGES, check_param_range

    return check_param_range("dt_s", dt_s, PARAM_RANGES["dt_s"])  # (ModelParams' own check)


def equilibria(lambdas_mm, *, palate=True, model=None, names=None, models=None,
               raise_on_failure=True):
    """Settled postures of several λ vectors at once (one batch).  With
    ``raise_on_failure=False`` a failed settle gives a :class:`SimulationDiverged` in its place."""
    from .model import TongueModel

    model = model or TongueModel.default()
    lambdas_mm = np.atleast_2d(np.asarray(lambdas_mm, float))
    models = models or [model] * len(lambdas_mm)
    names = names or [""] * len(lambdas_mm)
    out = [None] * len(lambdas_mm)
    todo = []
    settle = (EQUILIBRIUM_DT_S, EQUILIBRIUM_TOL_MM_S)  # (what the disk cache's key depends on)
    for i, (lam, m) in enumerate(zip(lambdas_mm, models)):
        key = (tuple(np.round(lam, 9)), m.params, bool(palate), id(m.mesh), id(m.muscles))
        if key not in _equilibrium_cache:
            disk = disk_cache.load(lam, m, palate, settle)
            if disk is not None:
                _equilibrium_cache[key] = Equilibrium(target="", **disk)
        if key in _equilibrium_cache:
            out[i] = replace(_equilibrium_cache[key], target=names[i])
        else:
            todo.append((i, key))
    if todo:
        sim = Simulator(model, batch=len(todo), palate=palate, models=[models[i] for i, _ in todo])
        lam = np.array([lambdas_mm[i] for i, _ in todo])
        t, speed = sim.settle(lam, dt_s=EQUILIBRIUM_DT_S, tol_mm_s=EQUILIBRIUM_TOL_MM_S,
                              raise_on_failure=raise_on_failure)
        # a failure is named by its place in the caller's list, not in this batch
        failed = sim.failures(EQUILIBRIUM_DT_S, labels=[
            f"settle {i}" + (f" [{names[i]}]" if names[i] else "") for i, _ in todo])
        for j, (i, key) in enumerate(todo):
            if j in failed:
                out[i] = failed[j]
                continue
            eq = Equilibrium(target=names[i], lambda_mm=lam[j].copy(), nodes_mm=sim.state.x[j].copy(),
                             muscle_force_n=sim.state.mforce[j].copy(),
                             youngs_modulus_pa=sim.state.E[j].copy(),
                             penetration_mm=_full_penetration(sim, j),
                             settle_time_s=float(t[j]), residual_speed_mm_s=float(speed[j]),
                             palate=bool(palate))
            _equilibrium_cache[key] = eq
            disk_cache.save(eq, models[i], palate, settle)
            out[i] = eq
    return out




def equilibrium(target, palate=True, *, model=None, targets=None, **overrides) -> Equilibrium:
    """The settled posture for a target name (``"a"``, ``"k_back"``, …) or a λ vector (mm)."""
    from .control import as_lambda_vector, check_lambda, resolve_targets
    from .errors import check_bool

    palate = check_bool("palate", palate)
    model = _model_with(model, overrides)
    rest = model.muscles.rest_lambda_mm()
    if isinstance(target, str):
        table = resolve_targets(targets, rest)
        if target not in table:
            from .errors import UnknownNameError

            raise UnknownNameError("target", target, ", ".join(sorted(table)), "is not a known target")
        lam, name = table[target], target
    else:
        lam, name = check_lambda(as_lambda_vector(target), rest), "custom"
    return equilibria([lam], palate=palate, model=model, names=[name])[0]



def _spec_kwargs(spec):
    if isinstance(spec, str):
        return {"sequence": spec}
    if isinstance(spec, dict):
        if "sequence" not in spec:
            from .errors import UnknownNameError

            raise UnknownNameError("spec", spec, "a dict with a 'sequence' key and simulate() keywords",
                                   "has no 'sequence' key")
        return dict(spec)
    raise TypeError(f"a batch spec is a sequence string or a dict, got {type(spec).__name__}")


def simulate(sequence, *, dt_s=None, palate=True, targets=None, timing_ms=None, model=None,
             k_target=None, **overrides):
    """Simulate one V1-[k]-V2 sequence from the settled V1 posture.

    ``sequence`` e.g. ``"aka"``; ``dt_s`` the time step (default ``model.params.dt_s``);
    ``palate`` False removes the palate (Figure 14); ``targets`` {name: λ} overrides;
    ``timing_ms`` a :class:`~tongue_ti.control.Timing` or dict of its fields; ``k_target``
    forces ``"k_front"``/``"k_back"``; any other keyword is a :class:`ModelParams` field.
    Returns a :class:`~tongue_ti.results.SimulationResult`.
    """
    return simulate_batch([dict(sequence=sequence, dt_s=dt_s, palate=palate, targets=targets,
                                timing_ms=timing_ms, model=model, k_target=k_target, **overrides)])[0]


MAX_RECORD_BYTES = 4 * 2 ** 30  # a batch's recorded states, allocated before it runs


def _check_record_size(batch, n_records, model, t_end_s):
    from .errors import InputError

    mesh = model.mesh
    per_record = 8 * (2 * mesh.n_nodes + N_MUSCLES + 2 * mesh.n_nodes + mesh.n_elements + 1)
    need = batch * n_records * per_record
    if need > MAX_RECORD_BYTES:
        raise InputError("timing_ms (total duration)", round(1e3 * t_end_s, 3),
                         f"runs whose records fit in {MAX_RECORD_BYTES / 2 ** 30:g} GiB (here "
                         f"about {MAX_RECORD_BYTES / (per_record * batch) * RECORD_INTERVAL_S:.0f}"
                         f" s per run for a batch of {batch})",
                         f"would record {need / 2 ** 30:.1f} GiB")


def simulate_batch(specs, *, model=None, on_failure="raise"):
    """Run several simulations in one batched launch; returns one SimulationResult each.

    Each spec is a sequence string or a dict of :func:`simulate` keyword arguments.  Specs that
    share time step, palate switch, mesh thickness, Poisson ratio, density and inertia width run
    together.
    ``on_failure``: ``"raise"`` (default) stops at the first run that diverges and raises its
    :class:`SimulationDiverged`; ``"return"`` lets the other runs finish and puts the
    :class:`SimulationDiverged` of each failed run in its place in the returned list (sweeps).
    """
    if on_failure not in ("raise", "return"):
        raise ValueError(f"on_failure={on_failure!r}: allowed values are 'raise' and 'return'")
    if isinstance(specs, (str, dict)):
        from .errors import InputTypeError

        raise InputTypeError("specs", specs, "a list of sequence strings or simulate() keyword "
                             "dicts, e.g. ['aka', 'iki']", f"is a single {type(specs).__name__}")
    from .control import Timing, parse_sequence, resolve_targets, sequence_schedule
    from .errors import check_bool
    from .results import SimulationResult

    prepared = []
    for spec in specs:
        kw = _spec_kwargs(spec)
        sequence = kw.pop("sequence")
        m = kw.pop("model", None) or model
        dt = kw.pop("dt_s", None)
        pal = check_bool("palate", kw.pop("palate", True))
        targets = kw.pop("targets", None)
        timing = Timing.from_any(kw.pop("timing_ms", None))
        k_target = kw.pop("k_target", None)
        m = _model_with(m, kw)
        dt = _check_dt(m.params.dt_s if dt is None else dt)
        seq = parse_sequence(sequence, k_target)
        table = resolve_targets(targets, m.muscles.rest_lambda_mm())
        knots, lam = sequence_schedule(seq, table, timing)
        prepared.append(dict(model=m, dt=dt, palate=pal, seq=seq, knots=knots, lam=lam,
                             timing=timing, targets=table))
    results = [None] * len(prepared)
    groups: dict = {}
    for i, p in enumerate(prepared):
        par = p["model"].params
        # (the preconditioner too: a batch with a Jacobi run compiles the kernel instance in
        # which a failed band factor switches its run to Jacobi, which would couple the runs)
        key = (p["dt"], p["palate"], *_mesh_key(par), id(p["model"].mesh),
               par.preconditioner == "jacobi")
        groups.setdefault(key, []).append(i)
    for key, idx in groups.items():  # every group's records fit before anything runs
        t_end = max(prepared[i]["knots"][-1] for i in idx)
        n_rec = int(round(t_end / key[0])) // max(1, int(round(RECORD_INTERVAL_S / key[0]))) + 1
        _check_record_size(len(idx), n_rec, prepared[idx[0]]["model"], t_end)
    for key, idx in groups.items():
        dt, pal = key[0], key[1]
        models = [prepared[i]["model"] for i in idx]
        starts = equilibria([prepared[i]["lam"][0] for i in idx], palate=pal, model=models[0],
                            names=[prepared[i]["seq"].v1 for i in idx], models=models,
                            raise_on_failure=on_failure == "raise")
        for i, eq in zip(idx, starts):
            if isinstance(eq, SimulationDiverged):  # the V1 posture itself did not settle
                v1 = prepared[i]['seq'].v1
                results[i] = SimulationDiverged(
                    f"the starting [{v1}] posture of run {i} did not settle: {eq}",
                    reason=f"the starting [{v1}] posture did not settle (settle {eq.reason})")
        keep = [k for k, i in enumerate(idx) if results[i] is None]
        if not keep:
            continue
        idx, starts, models = [idx[k] for k in keep], [starts[k] for k in keep], [models[k] for k in keep]
        # each run stops at its own end (and keeps its own records): a shorter run of the
        # batch is not stepped on to the longest one's end
        ends = np.array([int(round(prepared[i]["knots"][-1] / dt)) for i in idx])
        n_steps = int(ends.max())
        rec_every = max(1, int(round(RECORD_INTERVAL_S / dt)))
        n_rec = n_steps // rec_every + 1
        sim = Simulator(models[0], batch=len(idx), palate=pal, n_records=n_rec, models=models)
        for b, i in enumerate(idx):
            sim.set_schedule(b, prepared[i]["knots"], prepared[i]["lam"])
            sim.set_positions(b, starts[b].nodes_mm)
        chunk_s = max(CHUNK_S / len(idx), MIN_CHUNK_S)
        interrupted = None  # steps done when Ctrl-C came: keep what they computed
        try:
            sim.run(n_steps, dt, rec_every=rec_every, chunk_steps=max(rec_every, int(chunk_s / dt)),
                    raise_on_failure=on_failure == "raise", end_steps=ends)
        except KeyboardInterrupt:
            interrupted = getattr(sim, "steps_done", 0)
        time_s = np.arange(n_rec) * rec_every * dt
        failed = sim.failures(dt, labels=[f"simulation {i}" for i in idx])
        for b, i in enumerate(idx):
            p = prepared[i]
            n = int(ends[b]) // rec_every + 1  # its own records
            # a failed run keeps the records before its failure as its partial result
            if b in failed:
                n = min(n, max(0, failed[b].step) // rec_every + 1)
            cut = interrupted is not None and interrupted < ends[b]  # (else it had ended)
            if cut:
                n = min(n, interrupted // rec_every + 1)
            t_b = time_s[:n]
            lam_t = np.array([np.interp(t_b, p["knots"], p["lam"][:, k]) for k in range(N_MUSCLES)]).T
            cf = _full_penetration(sim, b, sim.state.rec_cf[b, :n]) if pal else np.zeros((n, sim.model.mesh.n_nodes))
            pen = _full_penetration(sim, b, sim.state.rec_pen[b, :n]) if pal else np.zeros_like(cf)
            config = {"sequence": p["seq"].text, "k_target": p["seq"].consonant_target,
                      "dt_s": dt, "palate": pal, "timing_ms": asdict(p["timing"]),
                      "targets": {k: v.tolist() for k, v in p["targets"].items()},
                      "params": _params_dict(p["model"].params)}
            if p["model"].source:
                config["speaker"] = p["model"].source
            stats = solver_stats(sim.state.stats[b])
            stats["start_residual_speed_mm_s"] = starts[b].residual_speed_mm_s
            stats.update(_mesh_quality(sim.state.rec_x[b, :n], p["model"].mesh, t_b, p["seq"].text))
            result = SimulationResult(
                time_s=t_b, nodes_mm=sim.state.rec_x[b, :n].copy(), muscle_force_n=sim.state.rec_m[b, :n].copy(),
                contact_force_n=cf, penetration_mm=pen, youngs_modulus_pa=sim.state.rec_E[b, :n].copy(),
                lambda_mm=lam_t, tracked_nodes=p["model"].tracked_nodes, dt_s=dt,
                sequence=p["seq"].text, palate=pal, config=config, stats=stats,
                palate_distance_mm=_palate_distance(sim.state.rec_gap[b, :n]) if pal else None)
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



def _mesh_quality(nodes_series, mesh, time_s, label):
    """The run's smallest Gauss-point det J / rest (geometry.worst_jacobian_ratio) for ``stats``;
    warns when an element folded (≤ 0): the run goes on, but the tissue near it is not
    trustworthy (a fold is not a divergence: the element's area may be intact)."""
    import warnings

    from .errors import QualityWarning
    from .geometry import worst_jacobian_ratio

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
    from .control import SILENT_FRACTION
    from .model import TongueModel

    model = model or TongueModel.default()
    rest = model.muscles.rest_lambda_mm()
    lams = []
    for k in range(N_MUSCLES):
        lam = rest * SILENT_FRACTION
        lam[k] = rest[k] * fraction
        lams.append(lam)
    return dict(zip(MUSCLES, equilibria(lams, palate=palate, model=model, names=list(MUSCLES),
                                        raise_on_failure=False)))
