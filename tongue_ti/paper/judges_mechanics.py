"""The claims on the model's mechanics and postures: the palate's influence (§3.4, Fig 14),
contact (§2.2.4), the mesh check, muscle forces and moduli (§2.2.3), each muscle's action
(Fig 3, §2.1.1) and the targets (§3.1.3)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .claims import Claim
from .judges_verdicts import NOT_RUN, margin_of
from .measures import MAIN_MUSCLES, MUSCLE_ACTION_CLAIMS, model_or_default, peak_forces_and_moduli
from ..model.muscles import MUSCLES

__all__ = ["target_checks"]


def claims_fig14(cmp):
    ids = (("fig14_target_reached", "without palate the virtual [k] target is reached"),
           ("fig14_paths_separate", "without palate the VC and CV paths keep their separation "
                                    "(the loop stays open)"),
           ("fig14_differ_after_contact", "with and without palate the trajectories coincide "
                                          "until first contact and differ after it"))
    if cmp is None:
        return [Claim(i, "§3.4, Fig 14", s, measured=NOT_RUN.format("the no-palate comparison"))
                for i, s in ids]
    # both rows are judged by their own measure (a run whose node 3 stays below the palate line
    # still has an RMS distance to the target and a loop area); the crossing is context
    out = _claims_fig14_reached(cmp, ids)
    if cmp.instants.get("node3_up") is None:
        out[0] = replace(out[0], measured=out[0].measured + " (node 3 itself never passes the "
                                                           "palate line)")
    if cmp.first_contact_index is None:
        out.append(Claim(ids[2][0], "§3.4, Fig 14", ids[2][1],
                         measured="not measured: the palate run makes no contact"))
    else:
        out.append(Claim(ids[2][0], "§3.4, Fig 14", ids[2][1],
                         measured=f"largest tracked-node distance between the runs: before first "
                                  f"contact {cmp.max_gap_before_mm:.2f} mm, after "
                                  f"{cmp.max_gap_after_mm:.2f} mm",
                         tolerance="before < 0.2 mm, after > 0.5 mm",
                         holds=bool(cmp.max_gap_before_mm < 0.2 and cmp.max_gap_after_mm > 0.5),
                         **margin_of([("0.2 mm − before", 0.2 - cmp.max_gap_before_mm, "mm"),
                                    ("after − 0.5 mm", cmp.max_gap_after_mm - 0.5, "mm")])))
    return out


def _claims_fig14_reached(cmp, ids):
    out = [Claim(ids[0][0], "§3.4, Fig 14", ids[0][1],
                 measured=f"RMS dorsal distance to the virtual target at the end of the [k] "
                          f"hold {cmp.target_distance_mm:.2f} mm",
                 tolerance="< 1 mm", holds=bool(cmp.target_distance_mm < 1.0),
                 **margin_of([("1 mm − distance", 1.0 - cmp.target_distance_mm, "mm")]))]
    a_p, a_n = cmp.loop_area_mm2
    out.append(Claim(ids[1][0], "§3.4, Fig 14", ids[1][1],
                     measured=f"node 3 loop area without palate {a_n:+.1f} mm² (with palate "
                              f"{a_p:+.1f} mm²)",
                     tolerance="|area| ≥ 1 mm²", holds=bool(abs(a_n) >= 1.0),
                     **margin_of([("|area| − 1 mm²", abs(a_n) - 1.0, "mm²")])))
    return out


def claims_contact(results):
    st = "penetration and contact oscillation < 0.1 mm"
    if not results:
        return [Claim("contact_penetration", "§2.2.4", st, measured=NOT_RUN.format("a VCV"))]
    pen = {s: r.max_penetration_mm() for s, r in results.items() if r.palate}
    osc = {s: r.penetration_oscillation_mm() for s, r in results.items() if r.palate}
    closed = [s for s, r in results.items() if r.palate and r.closure_index is not None]
    if not closed:
        return [Claim("contact_penetration", "§2.2.4", st,
                      measured="not measured: no run made palatal contact ("
                               + ", ".join(results) + ")")]
    ps, os_ = max(pen, key=pen.get), max(osc, key=osc.get)
    return [Claim("contact_penetration", "§2.2.4", st,
                  measured=f"max penetration {pen[ps]:.3f} mm ([{ps}]), max oscillation "
                           f"{osc[os_]:.3f} mm ([{os_}]) over {len(pen)} run(s), "
                           f"{len(closed)} with closure",
                  tolerance="both < 0.1 mm", holds=bool(pen[ps] < 0.1 and osc[os_] < 0.1),
                  **margin_of([("0.1 mm − penetration", 0.1 - pen[ps], "mm"),
                             ("0.1 mm − oscillation", 0.1 - osc[os_], "mm")]))]


def claims_mesh(results, model=None):
    """A model check, not a claim of the paper: no element folds (docs/model.md, Geometry: tests
    ask for positive
    Jacobians at every Gauss point of the rest mesh; a run should keep them)."""
    from ..model.mesh import worst_jacobian_ratio

    st = ("model check (not a claim of the paper): every element's Jacobian stays positive at "
          "every Gauss point (no folded element)")
    if not results:
        return [Claim("mesh_no_folded_element", "model check", st, measured=NOT_RUN.format("a VCV"))]
    model = model_or_default(model)
    worst = {}
    for s, r in results.items():
        if "worst_jacobian_ratio" in (r.stats or {}):  # recorded by simulate
            e = int(r.stats["worst_jacobian_element"])
            worst[s] = {"ratio": float(r.stats["worst_jacobian_ratio"]), "element": e,
                        "column": e // (model.mesh.n_rows - 1), "row": e % (model.mesh.n_rows - 1),
                        "t_s": float(r.stats["worst_jacobian_time_s"])}
        else:
            w = worst_jacobian_ratio(r.nodes_mm, model.mesh)
            worst[s] = {**w, "t_s": float(r.time_s[w["frame"]])}
    folded = [s for s, w in worst.items() if w["ratio"] <= 0]
    s0 = min(worst, key=lambda s: worst[s]["ratio"])
    w = worst[s0]
    t_ms = 1e3 * w["t_s"]
    measured = (f"smallest Gauss-point det J / rest {w['ratio']:+.2f} in [{s0}] at {t_ms:.0f} ms, "
                f"element {w['element']} (column {w['column']}, row {w['row']}); "
                + (f"folded in {', '.join(f'[{s}]' for s in folded)}" if folded
                   else f"no folded element in {len(worst)} run(s)"))
    return [Claim("mesh_no_folded_element", "model check", st, measured=measured,
                  tolerance="> 0 in every run", holds=not folded,
                  **margin_of([(f"[{s}] det J ratio", w["ratio"], "") for s, w in worst.items()]))]


def claims_forces(results, model=None):
    sts = ("main-muscle forces (GGp, GGa, STY, HG) between 0.5 and 1.5 N",
           "muscle-element moduli 40–75 kPa at those forces")
    if not results:
        return [Claim(i, "§2.2.3", s, measured=NOT_RUN.format("a VCV"))
                for i, s in zip(("forces_main_muscles", "moduli_main_muscles"), sts)]
    peak = {m: max(peak_forces_and_moduli(r, model)[m][0] for r in results.values())
            for m in MAIN_MUSCLES}
    E_at = {}
    for m in MAIN_MUSCLES:
        best = max(results.values(), key=lambda r: r.muscle_force_n[:, MUSCLES.index(m)].max())
        E_at[m] = peak_forces_and_moduli(best, model)[m][1]
    f_ok = all(0.5 <= f <= 1.5 for f in peak.values())
    # the paper's band is the modulus *at* speech forces (0.5–1.5 N): a muscle that peaks outside
    # them is listed but not judged (its force is judged by the row above)
    judged = [m for m in MAIN_MUSCLES if 0.5 <= peak[m] <= 1.5]
    e_ok = all(40e3 <= E_at[m] <= 75e3 for m in judged) if judged else None
    tag = ", ".join(f"[{s}]" for s in results)
    return [Claim("forces_main_muscles", "§2.2.3", sts[0],
                  measured="peak force " + ", ".join(f"{m} {f:.2f} N" for m, f in peak.items())
                           + f" over {tag}",
                  tolerance="each peak in 0.5–1.5 N", holds=bool(f_ok),
                  **margin_of([(f"{m} {'− 0.5 N' if f < 1.0 else 'to 1.5 N'}",
                              min(f - 0.5, 1.5 - f), "N") for m, f in peak.items()])),
            Claim("moduli_main_muscles", "§2.2.3", sts[1],
                  measured="mean element modulus at the peak force " + ", ".join(
                      f"{m} {E_at[m] / 1e3:.0f} kPa" + ("" if m in judged else
                                                        f" (at {peak[m]:.2f} N, not judged)")
                      for m in MAIN_MUSCLES),
                  tolerance="each muscle that peaks in 0.5–1.5 N: 40–75 kPa",
                  holds=None if e_ok is None else bool(e_ok),
                  **margin_of([(f"{m} modulus in band",
                              min(E_at[m] - 40e3, 75e3 - E_at[m]) / 1e3, "kPa") for m in judged]))]


def claims_fig3(actions):
    if actions is None:
        return [Claim(f"fig3_{m}", "Fig 3, §2.1.1", f"{m} alone: {st}",
                      measured=NOT_RUN.format("the single-muscle equilibria"))
                for m, (st, _) in MUSCLE_ACTION_CLAIMS.items()]
    out = []
    # the command most muscles used (a muscle settled at a weaker one says so)
    common = float(np.median([b["fraction"] for b in actions.values() if "fraction" in b] or [0.0]))
    for m, (st, signs) in MUSCLE_ACTION_CLAIMS.items():
        a = actions.get(m)
        if a is None or a.get("holds") is None:
            out.append(Claim(f"fig3_{m}", "Fig 3, §2.1.1", f"{m} alone: {st}",
                             measured="not measured: " + (a or {}).get("reason", "no result")))
            continue
        meas = ", ".join(f"{d} {a[d]:+.2f} mm" for d, _ in signs)
        if abs(a.get("fraction", common) - common) > 1e-9:
            meas += (f" (at λ = {a['fraction']:.2f} × rest; at the others' {common:.2f} "
                     "its settle failed)")
        tol = ", ".join(f"{d} {'>' if s > 0 else '<'} {'+' if s > 0 else '−'}0.2 mm"
                        for d, s in signs)
        if "vote_margins_mm" not in a:
            out.append(Claim(f"fig3_{m}", "Fig 3, §2.1.1", f"{m} alone: {st}", measured=meas,
                             tolerance=tol, holds=bool(a["holds"]),
                             **margin_of([(d, s * a[d] - 0.2, "mm") for d, s in signs])))
            continue
        votes = a["vote_margins_mm"]
        meas += "; sign test at λ / rest λ = " + ", ".join(
            f"{f:.2f}: " + ("no settle" if v is None else "holds" if v > 0 else "fails")
            for f, v in votes.items())
        mg = margin_of([(f"median over {sum(v is not None for v in votes.values())} commands",
                       a["vote_median_mm"], "mm")])
        if mg and not a["vote_unanimous"]:
            mg["near_edge"] = True
            mg["margin"] += "; the commands disagree"
        out.append(Claim(f"fig3_{m}", "Fig 3, §2.1.1", f"{m} alone: {st}", measured=meas,
                         tolerance=tol + "; verdict: the majority of the settled commands",
                         holds=a["vote_holds"], **mg))
    return out


def target_checks(vowel_eqs: dict | None, consonant_eqs: dict | None, model=None) -> list:
    """docs/model.md, Targets and control: vowel equilibria (with palate) sit below the palate;
    consonant targets
    (no palate) are virtual, i.e. reach beyond the palatal contour."""
    from ..model.vocal_tract import palate_gap_mm

    model = model_or_default(model)
    out = []
    st_v = "vowel targets [a], [i], [u]: equilibria below the palate (no contact)"
    st_c = "consonant targets are virtual: without palate their equilibrium lies beyond it"
    if not vowel_eqs:
        out.append(Claim("targets_vowels_below", "§3.1.3", st_v, measured=NOT_RUN.format("the vowel targets")))
    else:
        gaps = {n: float(np.nanmin(palate_gap_mm(e.nodes_mm, model.mesh, model.vocal_tract)))
                for n, e in vowel_eqs.items()}
        pen = {n: float(np.max(e.penetration_mm)) for n, e in vowel_eqs.items()}
        ok = all(p <= 0 for p in pen.values())
        out.append(Claim("targets_vowels_below", "§3.1.3", st_v,
                         measured=", ".join(f"[{n}] min gap {g:.2f} mm" for n, g in gaps.items()),
                         tolerance="no penetration at equilibrium", holds=bool(ok),
                         **margin_of([(f"[{n}] gap", g, "mm") for n, g in gaps.items()])))
    if not consonant_eqs:
        out.append(Claim("targets_k_virtual", "§3.1.3", st_c, measured=NOT_RUN.format("the [k] targets")))
    else:
        gaps = {n: float(np.nanmin(palate_gap_mm(e.nodes_mm, model.mesh, model.vocal_tract)))
                for n, e in consonant_eqs.items()}
        out.append(Claim("targets_k_virtual", "§3.1.3", st_c,
                         measured=", ".join(f"{n}: smallest gap to the palate {g:+.2f} mm (negative: beyond)"
                                            for n, g in gaps.items()),
                         tolerance="each reaches > 0 mm beyond the palate",
                         holds=bool(all(g < 0 for g in gaps.values())),
                         **margin_of([(f"{n} beyond the palate", -g, "mm") for n, g in gaps.items()])))
    return out
