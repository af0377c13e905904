"""Throughput of the stability maps (tongue_ti.studies.stability, issue 17 item 4): the maps of [aka],
[uku] and [iki] in this process or on a Dask LocalCluster, runs per second.

    python benchmarks/stability_throughput.py [--n 21] [--half-range 0.25]
        [--scheduler in-process|local:N|tcp://HOST:PORT] [--batch-size 8] [--csv F] [--json F]

The time counted is :func:`tongue_ti.studies.stability.stability_maps`'s: from the first chunk
submitted to the last row back, each process's (or worker's) first chunk loading the Taichi
kernels included; a LocalCluster's start is timed apart.  Points outside the λ range are not
runs and not counted.  It prints each sequence's ±5 % share and nearest reversals too.
"""
from __future__ import annotations

import argparse
import json
import time

from tongue_ti.studies import stability


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=stability.FULL_N, help="grid points per axis")
    ap.add_argument("--half-range", type=float, default=stability.FULL_HALF_RANGE,
                    help="± range of both axes (fraction of rest λ)")
    ap.add_argument("--scheduler", default="in-process",
                    help="in-process, local:N (a LocalCluster of N worker processes) or tcp://…")
    ap.add_argument("--batch-size", type=int, default=8)
    ap.add_argument("--sequences", nargs="+", default=list(stability.SEQUENCES))
    ap.add_argument("--csv", help="write every row of the maps to this CSV file")
    ap.add_argument("--json", help="write the timing to this JSON file")
    a = ap.parse_args(argv)
    grid = stability.StabilityGrid.centred(a.n, a.half_range)
    client = cluster = None
    start_s = 0.0
    if a.scheduler != "in-process":
        from distributed import Client, LocalCluster

        t0 = time.perf_counter()
        if a.scheduler.startswith("local:"):
            cluster = LocalCluster(n_workers=int(a.scheduler[6:]), threads_per_worker=1,
                                   processes=True, dashboard_address=":0")
            client = Client(cluster)
        else:
            client = Client(a.scheduler)
        start_s = time.perf_counter() - t0
    try:
        maps = stability.stability_maps(a.sequences, grid, client=client,
                                        batch_size=a.batch_size)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    x = next(iter(maps.values())).extra
    out = {"grid": f"{a.n} x {a.n}, ±{a.half_range:g}", "sequences": a.sequences,
           "scheduler": a.scheduler, "batch_size": a.batch_size, "runs": x["runs_all"],
           "seconds": round(x["seconds"], 2), "runs_per_s": round(x["runs_per_s"], 3),
           "cluster_start_s": round(start_s, 2),
           "counts": {s: m.counts() for s, m in maps.items()}}
    print(f"{out['runs']} runs on grid {out['grid']} ({a.scheduler}, {a.batch_size} per batch): "
          f"{out['seconds']:.1f} s, {out['runs_per_s']:.3f} runs/s"
          + (f"; cluster started in {start_s:.1f} s" if start_s else ""))
    for s, m in maps.items():
        sh, rev = m.share(), m.reversals()["loop"]
        print(f"  [{s}] {m.counts()}; ±5 %: {sh['kept']}/{sh['measured']} keep the loop; nearest "
              "loop reversal " + ", ".join(
                  f"{k} {'none' if rev[k] is None else f'{100 * rev[k]:.1f} %'}"
                  for k in ("backward", "forward", "stronger", "weaker")))
    if a.csv:
        stability.write_csv(maps, a.csv)
    if a.json:
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)
    return out


if __name__ == "__main__":
    main()
