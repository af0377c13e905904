"""Run VCVs on a given model + target table and print the headline measures."""
import sys; sys.path.insert(0, "docs/research")
import numpy as np, tongue_ti
from tongue_ti.muscles import MUSCLES

def run_vcv(model=None, targets=None, seqs=("aka",), verbose=True, **kw):
    out = {}
    for s in seqs:
        try:
            r = tongue_ti.simulate(s, model=model, targets=targets, **kw)
        except Exception as e:
            print(f"  {s}: FAILED {e}"); out[s] = None; continue
        on, off = r.closure_s
        fs = r.forward_slide_mm()
        pk = r.peak_muscle_force_n()
        X = r.nodes_mm
        area = r.summary().get("max_area_change_pct", None)
        n3 = r.tracked_nodes[2]
        idx = r.closure_index
        line = (f"  {s}: closure {1e3*on:.0f}-{1e3*off:.0f} ms  fwd slide n1..4 {np.round(fs,2).tolist()}  "
                f"loops {r.loop_orientation()}  peak F " + " ".join(f"{k} {v:.2f}" for k, v in pk.items() if v > 0.05))
        print(line)
        if verbose:
            t = r.time_s
            for tt in (0.0, 0.15, 0.18, on, 0.21, 0.25, off if off == off else 0.28, 0.31, 0.46):
                if tt != tt: continue
                i = int(np.argmin(abs(t - tt)))
                print(f"     t={1e3*t[i]:5.0f} n3={X[i, n3].round(2).tolist()} pen={r.penetration_mm[i].max():.3f} F(GGp,STY,HG,GGa)={r.muscle_force_n[i,[0,3,2,1]].round(2).tolist()}")
        out[s] = r
    return out

if __name__ == "__main__":
    run_vcv(seqs=sys.argv[1:] or ("aka",))
