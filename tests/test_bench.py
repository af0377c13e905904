"""The benchmark's SciPy baseline (benchmarks/bench.py) solves the same passive problem as the
tongue_ti kernel: a short run of the linear passive tongue under gravity agrees step by step."""
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import tongue_ti
from tongue_ti.model import fem

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("tongue_ti_bench", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop(spec.name, None)


def test_scipy_baseline_matches_tongue_ti_passive_linear(bench):
    model = tongue_ti.TongueModel.default()
    prob = bench.passive_problem(model)
    # the vectorised element is the NumPy reference element
    ref = np.array([fem.element_stiffness(prob.X[q], model.params.E_passive_pa, model.params.nu,
                                          model.params.thickness_mm) for q in prob.quads])
    assert np.abs(prob.Ke - ref).max() <= 1e-12 * np.abs(ref).max()

    n, dt = 20, model.params.dt_s
    lu_once, info_once = bench.scipy_backward_euler(prob, n, dt, "splu_once")
    lu_each, info_each = bench.scipy_backward_euler(prob, n, dt, "splu")
    cg, info_cg = bench.scipy_backward_euler(prob, n, dt, "cg", cg_rtol=1e-10)
    assert lu_once.shape == (n + 1, prob.n_nodes, 2)
    assert info_each["factorizations"] == n and info_cg["cg_iterations"] > 0
    assert np.abs(lu_each - lu_once).max() < 1e-10
    assert np.abs(cg - lu_once).max() < 1e-6
    # the tongue sags under gravity (the floor support takes part: it switches on after step 0)
    assert np.abs(lu_once[-1] - prob.X).max() > 0.05
    assert info_once["factorizations"] >= 2

    ti, info = bench.tongue_ti_passive(prob, bench.passive_model(model, cg_tol=1e-10), n, dt)
    assert info["steps"] == n and info["max_muscle_force_n"] == 0.0
    assert info["mass_rel_diff"] < 1e-10
    assert np.abs(ti - lu_once).max() < 1e-8
    if bench.has_param("preconditioner"):
        tj, _ = bench.tongue_ti_passive(
            prob, bench.passive_model(model, cg_tol=1e-10, preconditioner="jacobi"), n, dt)
        assert np.abs(tj - lu_once).max() < 1e-8


def test_each_figure_carries_its_machine_load_and_commit(bench):
    # what `make bench` writes beside every headline number (issue 30 item 5), on fabricated
    # timings: the machine (CPU model, cores), the commit (git rev-parse HEAD) and the load
    # average at the start and end of the part that measured it
    import subprocess

    mi = bench.machine_info("cpu")
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=BENCH.parents[1], capture_output=True,
                          text=True)
    if head.returncode == 0:  # a git checkout (not an unpacked archive)
        assert mi["commit"] == head.stdout.strip() and len(mi["commit"]) == 40
        assert mi["git_head"] == mi["commit"][:7] and isinstance(mi["tongue_ti_modified"], bool)
    assert mi["cpu"] == bench.cpu_model() and mi["cpu"] and mi["cores"] >= 1
    assert len(mi["load_average"]) == 3 and all(x >= 0 for x in mi["load_average"])

    res = {"machine": mi}
    part = bench.Section(res, "single")
    res["single"] = {"wall_s": 0.35}
    part.end()
    part = bench.Section(res, "batch")
    res["batch"] = {"per_simulation_s": 0.3, "throughput_vs_one_by_one": 1.2}
    part.end()
    figs = bench.figures(res)
    assert set(figs) == {"single_aka_s", "batch_per_simulation_s", "batch_throughput_vs_one_by_one"}
    for key, fig in figs.items():
        assert fig["cpu"] == mi["cpu"] and fig["cores"] == mi["cores"], key
        assert fig["commit"] == mi["commit"] and fig["measured"], key
        assert fig["load_start"] >= 0 and fig["load_end"] >= 0, key
    assert figs["single_aka_s"]["value"] == 0.35 and figs["single_aka_s"]["unit"] == "s wall"
    sec = res["sections"]["batch"]
    assert sec["seconds"] >= 0 and len(sec["load_start"]) == len(sec["load_end"]) == 3
    line = bench.provenance_line(res)
    assert mi["cpu"] in line and f"{mi['cores']} cores" in line and "benchmarks/results.json" in line
    assert (mi["commit"] or "unknown")[:7] in line and "1-minute load" in line


def test_the_readme_says_where_its_performance_figures_come_from(bench):
    # README's performance paragraph quotes benchmarks/results.json: the same commit and the
    # same one-[aka] figure
    import json

    root = BENCH.parents[1]
    res = json.loads((root / "benchmarks" / "results.json").read_text())
    text = (root / "README.md").read_text()
    section = text[text.index("## Performance"):].split("\n## ", 1)[0]
    assert "benchmarks/results.json" in section
    commit = (res["machine"].get("commit") or res["machine"]["git_head"])[:7]
    assert f"commit {commit}" in section, commit
    assert f"{res['single']['wall_s']:.2f} s" in section
