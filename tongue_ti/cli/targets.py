"""``tongue-ti targets``: every target's λ per muscle and, unless ``--no-equilibrium``, the
landmarks of its settled posture."""
from __future__ import annotations

from .display import Progress, progress_enabled
from .options import build_config


def cmd_targets(args) -> int:
    import numpy as np

    from ..model.control import TARGET_NAMES, resolve_targets, target_document
    from ..model.params import TongueModel
    from ..model.muscles import MUSCLES

    cfg = build_config(args)
    model = (cfg.model() or TongueModel.default()).with_params(**cfg.params)
    rest = model.muscles.rest_lambda_mm()
    table = resolve_targets(cfg.simulate_kwargs().get("targets"), rest)
    full_doc = target_document(cfg.targets_file)
    doc = full_doc.get("targets", {})
    names = [n for n in TARGET_NAMES if n in table]
    if cfg.speaker:
        print(f"speaker {cfg.speaker}; targets "
              + (f"from {cfg.targets_file}" if cfg.targets_file else
                 "carried over from the shipped ones as fractions of rest λ (a first guess: "
                 "python -m tongue_ti.studies.calibration --speaker FILE calibrates them)"))
    print("λ (mm) per muscle; * = below the rest λ (recruited)")
    print(f"{'target':<9}" + "".join(f"{m:>9}" for m in MUSCLES) + "   description")
    print(f"{'rest':<9}" + "".join(f"{v:9.2f}" for v in rest))
    for n in names:
        cells = "".join(f"{v:8.2f}{'*' if v < rest[k] - 1e-9 else ' '}"
                        for k, v in enumerate(table[n]))
        source = " (from --config/--target)" if n in cfg.targets else ""
        print(f"{n:<9}{cells}  {doc.get(n, {}).get('description', '')}{source}")
    criteria = full_doc.get("criteria", {})
    if criteria and not cfg.targets:
        print("\ncalibration criteria (" + str(cfg.targets_file) + ")")
        for n in names:
            failed = [r["criterion"] for r in criteria.get(n, []) if not r["holds"]]
            print(f"{n:<9}" + ("all hold" if not failed else "FAIL: " + "; ".join(failed)))
    if args.no_equilibrium:
        return 0

    from ..engine.simulate import EQUILIBRIUM_TOL_MM_S, equilibria

    status = Progress(None, "settling the targets", progress_enabled(args))
    status.update(0)
    try:
        eqs = equilibria([table[n] for n in names], palate=cfg.palate, model=model, names=names,
                         raise_on_failure=False, motions=_held_motions(cfg.motion, names))
    finally:
        status.clear()
    mesh = model.mesh
    dors = np.asarray(mesh.dorsal_nodes)
    print(f"\nequilibria ({'with' if cfg.palate else 'without'} palate, settled to "
          f"{EQUILIBRIUM_TOL_MM_S:g} mm/s); positions x, y in mm (x grows backwards)")
    print(f"{'target':<9}{'dorsum top':>14}" + "".join(f"{f'node {j + 1}':>14}" for j in range(4))
          + f"{'max pen mm':>12}{'GGp N':>7}{'STY N':>7}{'HG N':>7}")
    for n, eq in zip(names, eqs):
        if isinstance(eq, Exception):
            print(f"{n:<9} failed: {' '.join(str(eq).split())}")
            continue
        top = dors[int(np.argmax(eq.nodes_mm[dors, 1]))]
        cells = [eq.nodes_mm[top]] + [eq.nodes_mm[i] for i in model.tracked_nodes]
        f = dict(zip(MUSCLES, eq.muscle_force_n))
        print(f"{n:<9}" + "".join(f"{x:7.1f},{y:6.1f}" for x, y in cells)
              + f"{float(eq.penetration_mm.max()):12.3f}{f['GGp']:7.2f}{f['STY']:7.2f}{f['HG']:7.2f}")
    return 0


def _held_motions(table, names):
    """Per target, the jaw and hyoid it settles with from --jaw-deg / --hyoid-mm (a value held,
    or the target's own entry; ``knots`` are a run's, not a posture's: refused)."""
    if not table:
        return None
    from ..engine.config_base import ConfigError
    from ..engine.motion import held_values

    if "knots" in table:
        raise ConfigError("[motion] knots belong to a run; 'tongue-ti targets' settles each "
                          "target with a jaw_deg / hyoid_mm value (held, or per target name)")

    def of(key, name):
        v = table.get(key)
        return v.get(name) if isinstance(v, dict) else v

    return [held_values(of("jaw_deg", n), of("hyoid_mm", n)) for n in names]
