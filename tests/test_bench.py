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
