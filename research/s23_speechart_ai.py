"""S23 (issue 29 items 2, 4, 5): SPEECHart's plans on this project's tongue (simulate_plan,
equivalent=False: this project's model on the speaker's geometry; the SPEECHart-equivalent
configuration is not built yet). For each speaker, its shipped 'ai' result
(../shared/speechart/reference/<spk>_demo_ai.npz) is rerun with the jaw and the hyoid still (they
are not model inputs yet) and compared over all 221 nodes and every frame (this run interpolated
linearly to SPEECHart's frame times): RMS and worst node distance, also against SPEECHart's own
run of the same plan with the jaw and hyoid still (Octave, --octave-kit), which isolates the
tongue models. --vcv adds a V-[k]-V plan through the palate on m1: [aka] with this project's
target fractions on SPEECHart's rest lambda (50 ms to [a], 250 ms hold, then Table I). The
Octave results go to research/data/s23/ (git-ignored: they are SPEECHart's numbers)."""
import argparse

# the Octave driver: one plan matrix (13 x n) through SPEECHart's UtteranceProducer
OCTAVE_DRIVER = r"""% S23 (issue 29): one SPEECHart utterance plan under Octave, from a plan matrix.
% Environment: SPEECHART_OCT (the kit's oct/ folder), SPK (speaker), PLAN (a 13 x n matrix, one
% column per target; rows durTransition, durHold (s), deltaLambda GGP GGA HYO STY VER SL IL (mm),
% jawRotation (deg), lipProtrusion (mm), lipRotation (deg), hyoid_mov (mm)), TAG (output name),
% TARGETS (one letter per target, optional).
1;
addpath(genpath(getenv('SPEECHART_OCT')));
spk = getenv('SPK'); tag = getenv('TAG');
P = dlmread(getenv('PLAN'));
targets = getenv('TARGETS'); if numel(targets) ~= columns(P), targets = repmat('x', 1, columns(P)); end
names = {'durTransition', 'durHold', 'deltaLambdaGGP', 'deltaLambdaGGA', 'deltaLambdaHYO', ...
         'deltaLambdaSTY', 'deltaLambdaVER', 'deltaLambdaSL', 'deltaLambdaIL', 'jawRotation', ...
         'lipProtrusion', 'lipRotation', 'hyoid_mov'};
s = feval(['load_' spk '_model']);
producer = UtteranceProducer(SpeakerModel(s));
plan = UtterancePlan(targets);
for i = 1:13
  plan.(names{i}) = P(i, :);
end
t0 = tic;
[~, utt] = producer.simulateMovement(plan, false);
wall = toc(t0);
printf('WALL %.1f s\n', wall);
utt.wall_s = wall;
for i = 1:13
  utt.(names{i}) = plan.(names{i});
end
save('-v7', [tag '_octave.mat'], '-struct', 'utt');
"""
FIELD_ORDER = ("durTransition", "durHold", "deltaLambdaGGP", "deltaLambdaGGA", "deltaLambdaHYO",
               "deltaLambdaSTY", "deltaLambdaVER", "deltaLambdaSL", "deltaLambdaIL", "jawRotation",
               "lipProtrusion", "lipRotation", "hyoid_mov")
# this project's [a] and k_back targets as fractions of the rest lambda (tongue_ti/data/targets.json;
# the muscles not recruited are silent at 1.1)
AKA_FRACTIONS = {"a": {"HYO": 0.75, "GGA": 0.95}, "k": {"IL": 0.95, "STY": 0.6, "GGP": 0.55}}
SILENT = 1.1
NODE3 = 13 * 7 + 12  # tracked node 3: column 7, row 12


def run_octave(kit, spk, tag, plan, out):
    """SPEECHart's run of ``plan`` under Octave (skipped when its result is there)."""
    import os
    import subprocess
    import time

    import numpy as np

    mat = out / f"{tag}_octave.mat"
    if mat.exists():
        return mat
    (out / "s23_plan.m").write_text(OCTAVE_DRIVER)
    fields = plan.to_fields()
    np.savetxt(out / f"{tag}.txt", np.array([fields[f] for f in FIELD_ORDER]), fmt="%.6f")
    env = {**os.environ, "SPEECHART_OCT": str(kit / "oct"), "SPK": spk,
           "PLAN": f"{tag}.txt", "TAG": tag, "TARGETS": plan.targets}
    t0 = time.time()
    with open(out / f"{tag}.log", "w") as log:
        subprocess.run(["octave", "--no-gui", "--quiet", "--path", str(kit / "run"), "s23_plan.m"],
                       cwd=out, env=env, stdout=log, stderr=subprocess.STDOUT, check=True)
    print(f"  Octave {tag}: {time.time() - t0:.0f} s", flush=True)
    return mat


def report(label, result, utt, wall_s=None, names=("ours", "SPEECHart"), targets=""):
    import numpy as np

    from tongue_ti.studies.speechart_runs import compare_nodes

    c = compare_nodes(result.time_s, result.nodes_mm, utt.time_s, utt.nodes_mm)
    d = compare_nodes(result.time_s, result.nodes_mm, utt.time_s, utt.nodes_mm,
                      nodes=range(12, 221, 13))
    ours_x = result.nodes_mm[:, NODE3, 0] - result.nodes_mm[0, NODE3, 0]
    theirs_x = utt.nodes_mm[:, NODE3, 0] - utt.nodes_mm[0, NODE3, 0]
    print(f"  vs {label}: RMS {c['rms_mm']:.2f} mm, worst {c['worst_mm']:.2f} mm (node "
          f"{c['worst_node']} = column {c['worst_node'] // 13}, row {c['worst_node'] % 13}, "
          f"t = {1e3 * c['worst_time_s']:.0f} ms), last frame RMS {c['final_rms_mm']:.2f} mm; "
          f"dorsal row RMS {d['rms_mm']:.2f} mm, worst {d['worst_mm']:.2f} mm; {c['frames']} frames"
          + (f"; SPEECHart's wall time {wall_s:.0f} s" if wall_s else ""))
    print(f"     node 3 x from rest: {names[0]} {ours_x.min():+.2f} .. {ours_x.max():+.2f} mm, "
          f"{names[1]} {theirs_x.min():+.2f} .. {theirs_x.max():+.2f} mm")
    # the frame nearest the end of each target's hold
    ends = utt.plan.knot_times_s()[2::2]
    at = [int(np.argmin(np.abs(c["time_s"] - e))) for e in ends]
    print("     RMS at the end of each hold: " + ", ".join(
        f"{tg} ({1e3 * c['time_s'][i]:.0f} ms) {c['rms_by_frame_mm'][i]:.2f} mm"
        for tg, i in zip(targets or utt.plan.targets, at)))
    return c


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--speakers", nargs="*", default=["m1", "cs"], help="speakers with a shipped "
                    "'ai' result (default m1 cs)")
    ap.add_argument("--octave-kit", default=None, help="a folder built by ../shared/speechart/octave/"
                    "build.sh DIR: run SPEECHart's missing plans there (2-5 min each)")
    ap.add_argument("--vcv", action="store_true", help="also the [aka] plan on m1 (Octave result "
                    "needed: data/s23/m1_aka_octave.mat, or --octave-kit)")
    ap.add_argument("--no-palate", action="store_true", help="run ours without palate contact")
    ap.add_argument("--out-dir", default="research/data/s23", help="where the Octave results go")
    a = ap.parse_args(argv)

    import time
    from pathlib import Path

    from tongue_ti.model.speechart import SPEECHART_MUSCLES, UtterancePlan, read_utterance
    from tongue_ti.studies.speakers import speaker_dir
    from tongue_ti.studies.speechart_runs import simulate_plan

    folder = speaker_dir()
    out = Path(a.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    kit = Path(a.octave_kit).resolve() if a.octave_kit else None
    palate = not a.no_palate
    for spk in a.speakers:
        ref = read_utterance(folder / "reference" / f"{spk}_demo_ai.npz")
        print(f"== {spk} 'ai': {ref.plan}", flush=True)
        t0 = time.time()
        ours = simulate_plan(folder / f"{spk}_model.xml", ref.plan, equivalent=False, palate=palate,
                             still_articulators=True)
        print(f"  ours (jaw and hyoid still): {time.time() - t0:.1f} s wall, "
              f"{len(ours.time_s)} records", flush=True)
        report("the shipped result (jaw and hyoid moving)", ours, ref)
        still = ref.plan.with_articulators_still()
        mat = out / f"{spk}_ai_still_octave.mat"
        if kit is not None:
            mat = run_octave(kit, spk, f"{spk}_ai_still", still, out)
        if mat.exists():
            oc = read_utterance(mat)
            report("SPEECHart (Octave) with the jaw and hyoid still", ours, oc, oc.wall_s,
                   targets=ref.plan.targets)
            report("-- SPEECHart still against SPEECHart shipped (the jaw's share)", oc, ref,
                   names=("SPEECHart still", "shipped"))
        else:
            print(f"  (no {mat}: run with --octave-kit for SPEECHart's jaw-still run)")
    if a.vcv:
        ref = read_utterance(folder / "reference" / "m1_demo_ai.npz")
        # SPEECHart's rest lambda: the lambda of the last frame less the last target's delta
        last = {m: float(v[-1] - ref.plan.delta_lambda_mm[m][-1]) for m, v in ref.lambda_mm.items()}
        frac = {t: {m: AKA_FRACTIONS[t].get(m, SILENT) for m in SPEECHART_MUSCLES} for t in "ak"}
        delta = {m: [(frac[t][m] - 1.0) * last[m] for t in "aka"] for m in SPEECHART_MUSCLES}
        plan = UtterancePlan([0.05, 0.03, 0.03], [0.25, 0.10, 0.15], delta, targets="aka")
        print(f"== m1 [aka] (SPEECHart's rest lambda {dict((m, round(v, 3)) for m, v in last.items())} "
              f"mm): {plan}", flush=True)
        mat = out / "m1_aka_octave.mat"
        if kit is not None:
            mat = run_octave(kit, "m1", "m1_aka", plan, out)
        oc = read_utterance(mat) if mat.exists() else None
        if oc is not None:  # the plan SPEECHart ran
            plan = UtterancePlan.from_fields(oc.fields, targets="aka")
        t0 = time.time()
        ours = simulate_plan(folder / "m1_model.xml", plan, equivalent=False, palate=palate)
        print(f"  ours: {time.time() - t0:.1f} s wall", flush=True)
        if oc is not None:
            report("SPEECHart (Octave)", ours, oc, oc.wall_s, targets="aka")
        else:
            print(f"  (no {mat}: run with --octave-kit)")


if __name__ == "__main__":
    main()
