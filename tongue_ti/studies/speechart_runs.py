"""SPEECHart's utterance plans run on this project's tongue, and compared with its results
(issue 29 items 2 and 4).

:func:`simulate_plan` runs a :class:`~tongue_ti.model.speechart_utterance.UtterancePlan` on a
speaker from rest as SPEECHart does: the tongue at its rest mesh, at rest, every muscle at its
rest λ (no force), then λ = L0_max + Δλ ramped linearly over each target's transition and held
(``comLambda_adapt_jaw.m``); each fibre gets λ·(L0_f / L0_max), which is what this project's
kernels do with ``fib_scale``.  SPEECHart's muscles map onto this project's by
:data:`~tongue_ti.model.speechart_utterance.PROJECT_MUSCLE` (GGP→GGp, GGA→GGa, HYO→HG, STY→STY,
VER→VERT, SL→SL, IL→IL); L0_max is the longest rest fibre of the *project's* layout on the
speaker (:meth:`TongueModel.from_speechart`), since that is the layout that runs.

``equivalent=True`` is to run "the SPEECHart-equivalent configuration" (issue 29 item 3: its
fibre layout, boundary conditions, element, stiffening, force–velocity factor, damping, mass and
contact law as options of the model).  It is not built yet, so only ``equivalent=False`` (this
project's model on the speaker's geometry) runs.  Jaw and hyoid motion (item 1) are not model
inputs yet either: a plan that moves them is refused unless ``still_articulators=True`` runs it
with them still (the lips move no tongue node in SPEECHart; their entries are ignored).

:func:`compare_nodes` measures a run against a SPEECHart result: the node distances at the
file's frame times, this run's records interpolated linearly in time.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..engine.simulate import CHUNK_S, RECORD_INTERVAL_S, check_dt
from ..engine.simulator import Simulator
from ..errors import InputTypeError, check_bool
from ..model.mesh import worst_jacobian_ratio
from ..model.muscles import MUSCLES
from ..model.params import TongueModel, params_dict
from ..model.speechart_utterance import PROJECT_MUSCLE, SPEECHART_MUSCLES, UtterancePlan

__all__ = ["simulate_plan", "plan_schedule", "compare_nodes", "speaker_file_of", "TONGUE_MOVING_ENTRIES"]

# the plan entries that move tongue nodes in SPEECHart (the lips are contours only)
TONGUE_MOVING_ENTRIES = ("jaw_rotation_deg", "hyoid_mm")
# SPEECHart's muscle order -> index in this project's (GGp GGa HG STY SL IL VERT)
_INDEX = [MUSCLES.index(PROJECT_MUSCLE[m]) for m in SPEECHART_MUSCLES]


def plan_schedule(plan: UtterancePlan, rest_lambda_mm) -> tuple:
    """The λ knots of a plan on a tongue.

    Parameters
    ----------
    plan : UtterancePlan
        The plan.
    rest_lambda_mm : array_like
        (7,) the tongue's rest λ, this project's order (``model.muscles.rest_lambda_mm()``).

    Returns
    -------
    times_s : numpy.ndarray
        (2n + 1,) the knots (:meth:`UtterancePlan.knot_times_s`).
    lambda_mm : numpy.ndarray
        (2n + 1, 7) λ = rest + Δλ at the knots, this project's muscle order.

    Raises
    ------
    ValueError
        When a λ would be ≤ 0 (a Δλ below minus the muscle's rest length).
    """
    rest = np.asarray(rest_lambda_mm, float)
    delta = np.zeros((plan.n_targets * 2 + 1, len(MUSCLES)))
    delta[:, _INDEX] = plan.delta_lambda_knots()
    lam = rest[None, :] + delta
    if np.any(lam <= 0):
        k = int(np.argwhere(lam <= 0)[0, 1])
        raise ValueError(f"the plan takes λ_{MUSCLES[k]} to {lam[:, k].min():.3g} mm (rest "
                         f"{rest[k]:.3g} mm): a central command must stay > 0")
    return plan.knot_times_s(), lam


def _model_of(speaker_file, model, overrides):
    if model is None:
        model = TongueModel.from_speechart(speaker_file)
    elif not isinstance(model, TongueModel):
        raise InputTypeError("model", model, "None or a tongue_ti.TongueModel",
                             f"is a {type(model).__name__}")
    return model.with_params(**overrides) if overrides else model


def simulate_plan(speaker_file, plan, equivalent=True, palate=True, *, still_articulators=False,
                  dt_s=None, model=None, **overrides):
    """Run a SPEECHart plan on a speaker from rest, as SPEECHart does.

    Parameters
    ----------
    speaker_file : str or pathlib.Path
        The speaker's ``*_model.xml`` (:meth:`TongueModel.from_speechart`); ignored when
        ``model`` is given.
    plan : UtterancePlan
        The plan (e.g. ``read_utterance(path).plan``).
    equivalent : bool
        True: the SPEECHart-equivalent configuration (issue 29 item 3), not built yet: raises
        NotImplementedError.  False: this project's model on the speaker's geometry.
    palate : bool
        False runs without palate contact.
    still_articulators : bool
        True runs a plan that moves the jaw or the hyoid with them still (the result's
        ``config["articulators_held_still"]`` names the entries left out); False refuses it.
    dt_s : float, optional
        The time step (s); default the model's.
    model : TongueModel, optional
        The tongue instead of the speaker file's (e.g. with other parameters).
    **overrides
        :class:`ModelParams` fields.

    Returns
    -------
    SimulationResult
        Records every 1 ms from 0 (the rest mesh) to the plan's end, ``sequence`` the plan's
        targets, ``config`` the plan (SPEECHart's field names), the speaker and the parameters.

    Raises
    ------
    NotImplementedError
        For ``equivalent=True`` (item 3), or a plan with jaw or hyoid motion without
        ``still_articulators`` (item 1).
    InputError
        For a bad plan, time step or parameter.
    SimulationDiverged
        When the run fails.
    """
    if not isinstance(plan, UtterancePlan):
        raise InputTypeError("plan", plan, "a tongue_ti.model.speechart.UtterancePlan",
                             f"is a {type(plan).__name__}")
    if check_bool("equivalent", equivalent):
        raise NotImplementedError(
            "simulate_plan(equivalent=True): the SPEECHart-equivalent configuration (issue 29 "
            "item 3: SPEECHart's fibre layout, boundary conditions, element, stiffening, "
            "force-velocity factor, damping, mass and contact law) is not built yet; "
            "equivalent=False runs this project's model on the speaker's geometry")
    palate = check_bool("palate", palate)
    moving = {k: v for k, v in plan.moves_articulators().items() if k in TONGUE_MOVING_ENTRIES}
    if moving and not check_bool("still_articulators", still_articulators):
        raise NotImplementedError(
            f"simulate_plan: the plan moves {', '.join(f'{k}={list(v)}' for k, v in moving.items())}"
            ": jaw and hyoid motion are not model inputs yet (issue 29 item 1); "
            "still_articulators=True runs it with them still")
    m = _model_of(speaker_file, model, overrides)
    dt = check_dt(m.params.dt_s if dt_s is None else dt_s)
    knots, lam = plan_schedule(plan, m.muscles.rest_lambda_mm())
    n_steps = int(round(plan.duration_s / dt))
    rec_every = max(1, int(round(RECORD_INTERVAL_S / dt)))
    sim = Simulator(m, batch=1, palate=palate, n_records=n_steps // rec_every + 1)
    sim.set_schedule(0, knots, lam)
    sim.set_positions(0, m.mesh.nodes)
    sim.run(n_steps, dt, rec_every=rec_every, chunk_steps=max(rec_every, int(CHUNK_S / dt)))
    config = {"plan": {k: v.tolist() for k, v in plan.to_fields().items()},
              "targets": plan.targets, "equivalent": False, "dt_s": dt, "palate": palate,
              "start": "rest", "params": params_dict(m.params)}
    if moving:
        config["articulators_held_still"] = sorted(moving)
    if m.source:
        config["speaker"] = m.source
    result = sim.result(0, sequence=plan.targets, config=config)
    w = worst_jacobian_ratio(result.nodes_mm, m.mesh)
    result.stats.update(worst_jacobian_ratio=w["ratio"], worst_jacobian_element=w["element"],
                        worst_jacobian_time_s=float(result.time_s[w["frame"]]))
    return result


def compare_nodes(time_s, nodes_mm, ref_time_s, ref_nodes_mm, nodes=None) -> dict:
    """Node distances between a run and a reference at the reference's frame times.

    Parameters
    ----------
    time_s, nodes_mm : array_like
        The run: (T,) times (s) and (T, N, 2) nodes (mm), interpolated linearly in time.
    ref_time_s, ref_nodes_mm : array_like
        The reference (a SPEECHart :class:`~tongue_ti.model.speechart_utterance.Utterance`'s
        ``time_s`` and ``nodes_mm``); its frames after the run's last time are left out.
    nodes : array_like of int, optional
        The nodes compared (default all).

    Returns
    -------
    dict
        ``rms_mm`` (over the nodes and frames), ``worst_mm`` with its ``worst_node`` and
        ``worst_time_s``, ``final_rms_mm`` (the last frame compared), ``frames`` (how many),
        ``rms_by_frame_mm`` (F,) and ``time_s`` (F,).
    """
    t = np.asarray(time_s, float)
    x = np.asarray(nodes_mm, float)
    rt = np.asarray(ref_time_s, float)
    rx = np.asarray(ref_nodes_mm, float)
    sel = np.arange(x.shape[1]) if nodes is None else np.asarray(nodes, int)
    keep = rt <= t[-1] + 1e-12
    rt, rx = rt[keep], rx[keep][:, sel]
    flat = x[:, sel].reshape(len(t), -1)
    ours = np.array([np.interp(rt, t, flat[:, j]) for j in range(flat.shape[1])]).T
    d = np.linalg.norm(ours.reshape(rx.shape) - rx, axis=2)  # (F, n)
    f, n = np.unravel_index(int(np.argmax(d)), d.shape)
    by_frame = np.sqrt(np.mean(d ** 2, axis=1))
    return {"rms_mm": float(np.sqrt(np.mean(d ** 2))), "worst_mm": float(d[f, n]),
            "worst_node": int(sel[n]), "worst_time_s": float(rt[f]),
            "final_rms_mm": float(by_frame[-1]), "frames": int(len(rt)),
            "rms_by_frame_mm": by_frame, "time_s": rt}


def speaker_file_of(name_or_path) -> Path:
    """A speaker's file: a path as it is, or a name (``"m1"``) in
    :func:`tongue_ti.studies.speakers.speaker_dir`."""
    p = Path(name_or_path)
    if p.suffix == ".xml" or p.exists():
        return p
    from .speakers import speaker_dir

    return speaker_dir() / f"{name_or_path}_model.xml"
