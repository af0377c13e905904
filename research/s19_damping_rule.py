"""S19 (issue 26 item 5): the damping rule's table — for each target posture (the vowels settled
without the palate, k_front and k_back with it), the lowest damped mode of (M s² + C s + K)φ = 0
from the model's own linearisation (tongue_ti.engine.modes): ω = |s| and ζ = −Re s/|s|, the lowest
oscillatory mode beside it, at each Rayleigh α given; then the smallest α that gives ζ ≥ 0.7 in
every posture's lowest mode (tongue_ti.engine.modes.smallest_alpha_for_rule).  --kernel adds the same
table from the step's Newton matrix (system_matrices), which drops the corotational rotation
terms and takes the contact's chord slope.  --kinematics runs the nine VCVs at each α given (a
check against speech kinematics, not a tuning goal): per VCV the tracked nodes' peak speed while
closing and over the run, and the closing movement's duration and distance
(tongue_ti.paper.closing_kinematics)."""
import argparse


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--alpha", type=float, nargs="+", default=None,
                    help="Rayleigh α values (1/s) of the table (default: 15 and the model's)")
    ap.add_argument("--targets", default=None,
                    help="a targets JSON file (default: the package's tongue_ti/data/targets.json)")
    ap.add_argument("--zeta-min", type=float, default=0.7, help="the rule's ζ (default 0.7)")
    ap.add_argument("--kernel", action="store_true",
                    help="also the table from the Newton matrix of the step")
    ap.add_argument("--kinematics", action="store_true",
                    help="run the nine VCVs at each α and print their closing kinematics")
    a = ap.parse_args(argv)

    import json

    import numpy as np

    import tongue_ti
    from tongue_ti.engine import modes

    model = tongue_ti.TongueModel.default()
    targets = None
    if a.targets:
        with open(a.targets) as fh:
            targets = {k: v["lambda_mm"] for k, v in json.load(fh)["targets"].items()}
    alphas = a.alpha or sorted({15.0, model.params.rayleigh_alpha_per_s})
    lins = modes.target_linearisations(model, targets)
    print(f"model α = {model.params.rayleigh_alpha_per_s:g} 1/s, β = {model.params.rayleigh_beta_s:g} s, "
          f"μ = {model.params.mu_reflex_s:g} s; targets: {a.targets or 'package'}")
    for name, lin in lins.items():
        print(f"  {name:8s} palate {lin.palate!s:5s} contact nodes {list(lin.contact_nodes)}; "
              f"fit: M vs lumped mass {lin.mass_error:.1e}, J(h) quadratic to {lin.fit_residual:.1e}")
    kern = {}
    if a.kernel:
        eqs = modes.target_equilibria(model, targets)
        for name, eq in eqs.items():
            M, C, K = modes.kernel_matrices(model, eq, palate=name in modes.CONSONANTS)
            kern[name] = modes.Linearisation(
                target=name, palate=name in modes.CONSONANTS, free_dofs=lins[name].free_dofs,
                nodes_mm=eq.nodes_mm, mass=np.diag(M).copy(), damping=C, stiffness=K,
                alpha_per_s=model.params.rayleigh_alpha_per_s, mass_error=0.0, fit_residual=0.0)
    for alpha in alphas:
        print(f"\nα = {alpha:g} 1/s: lowest mode ω (rad/s), ζ; lowest oscillatory mode ω, ζ")
        for label, table in (("", lins), ("(Newton matrix) ", kern)):
            for name, pm in modes.rule_table(table, alpha).items():
                lo, osc = pm.lowest, pm.lowest_oscillatory
                o = f"{osc.omega_rad_s:7.2f} {osc.zeta:5.3f}" if osc else "   none"
                kind = "" if lo.oscillatory else " (real s: overdamped)"
                print(f"  {label}{name:8s} {lo.omega_rad_s:7.2f} {lo.zeta:5.3f}{kind:22s} | {o}")
    if a.kinematics:
        kinematics(model, targets, alphas)
    for osc in (False, True):
        amin = modes.smallest_alpha_for_rule(lins, zeta_min=a.zeta_min, oscillatory=osc)
        what = "lowest oscillatory mode" if osc else "lowest mode"
        print(f"\nsmallest α with ζ ≥ {a.zeta_min:g} in every posture's {what}: {amin:.2f} 1/s")


def kinematics(model, targets, alphas):
    import numpy as np

    import tongue_ti
    from tongue_ti.paper import SEQUENCES, closing_kinematics

    for alpha in alphas:
        m = model.with_params(rayleigh_alpha_per_s=alpha)
        runs = tongue_ti.simulate_batch([dict(sequence=q, targets=targets) for q in SEQUENCES],
                                        model=m)
        print(f"\nα = {alpha:g} 1/s: nodes 1-4 peak speed while closing (mm/s), closing duration "
              "(ms), distance (mm); peak speed over the run (mm/s)")
        rows = []
        for q, r in zip(SEQUENCES, runs):
            k = closing_kinematics(r)
            rows.append(k)
            f = lambda z, d=0: " ".join(f"{v:6.{d}f}" for v in z)
            print(f"  {q}: {f(k['peak_speed_mm_s'])} | {f(k['duration_ms'])} | "
                  f"{f(k['distance_mm'], 1)} | run {f(k['run_peak_speed_mm_s'])} | CG iterations "
                  f"{r.stats['cg_iterations']:.0f}, Newton {r.stats['newton_iterations']:.0f}")
        for key in ("peak_speed_mm_s", "duration_ms", "distance_mm", "run_peak_speed_mm_s"):
            v = np.array([k[key] for k in rows])
            print(f"  range {key}: {v.min():.1f}-{v.max():.1f}")


if __name__ == "__main__":
    main()
