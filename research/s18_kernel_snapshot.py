"""S18: a snapshot of what the kernels compute, to show that a refactor of the kernel boundary
(issue 19: the argpacks of kernels.step) leaves every result bit-identical on one machine.

`dump OUT.npz` runs [aka], [iki], [uku], [aka] with the Jacobi preconditioner and [aka] with
the Newton time step (nodes, muscle and contact forces, penetrations, moduli, solver
statistics), k_back's equilibrium with the palate, the implicit step's matrix and
preconditioner (system_matrices), one incremental potential and its gradient
(step_potential) and two static solves (linear and corotational); `compare A.npz B.npz` says
which arrays differ in any bit.  Run `dump` before and after the change, then `compare`."""
import argparse


def dump(path):
    import numpy as np

    import tongue_ti
    from tongue_ti.model import fem
    from tongue_ti.engine import Simulator

    out = {}
    runs = {"aka": {}, "iki": {}, "uku": {}, "aka_jacobi": dict(preconditioner="jacobi"),
            "aka_newton": dict(step_solver="newton")}
    for name, kw in runs.items():
        r = tongue_ti.simulate(name[:3], **kw)
        for k in ("nodes_mm", "muscle_force_n", "contact_force_n", "penetration_mm",
                  "youngs_modulus_pa"):
            out[f"{name}_{k}"] = np.asarray(getattr(r, k))
        out[f"{name}_stats"] = np.asarray([float(v) for v in r.stats.values() if np.isscalar(v)])
    out["eq_kback"] = tongue_ti.equilibrium("k_back", palate=True).nodes_mm
    sim = Simulator(tongue_ti.TongueModel.default(), batch=1)
    ok, out["A"], out["P"] = sim.state.system_matrices(0.1, 1e-3)
    x0 = sim.state.x[0].copy()
    phi = sim.state.step_potential(np.full_like(x0, 0.3), x0, np.zeros_like(x0), 0.1, 1e-3)
    out["phi"], out["phigrad"] = np.array(phi[:3]), phi[3]
    nodes = np.array([[0, 0], [1, 0], [2, 0], [0, 1], [1, 1], [2, 1.2]], float) * 10
    quads = np.array([[0, 1, 4, 3], [1, 2, 5, 4]])
    f = np.zeros((6, 2))
    f[2], f[5] = [0.01, 0.02], [0.0, -0.01]
    for form in ("linear", "corotational"):
        out[f"static_{form}"] = fem.static_solve(nodes, quads, 1e4, 0.49, 1.0, [0, 3], f, form)
    np.savez(path, **out)
    print(f"{len(out)} arrays written to {path}")


def compare(a_path, b_path):
    import numpy as np

    a, b = np.load(a_path), np.load(b_path)
    differ = [k for k in a if k not in b or not np.array_equal(a[k], b[k], equal_nan=True)]
    print(f"{len(a) - len(differ)} of {len(a)} arrays bit-identical; differ: {differ or 'none'}")
    return 1 if differ else 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("dump", help="write the snapshot").add_argument("out")
    c = sub.add_parser("compare", help="compare two snapshots bit by bit")
    c.add_argument("a")
    c.add_argument("b")
    args = ap.parse_args(argv)
    if args.command == "dump":
        dump(args.out)
        return 0
    return compare(args.a, args.b)


if __name__ == "__main__":
    raise SystemExit(main())
