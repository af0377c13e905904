"""Package contract: a silent, allocation-free import and one guarded ti.init."""
import subprocess
import sys

import pytest

import tongue_ti
from tongue_ti.muscles import MUSCLES


def _clean_env():
    import os

    env = dict(os.environ)
    for key in ("ENABLE_TAICHI_HEADER_PRINT", "TI_SKIP_VERSION_CHECK", "TI_LOG_LEVEL"):
        env.pop(key, None)
    return env


def test_import_prints_nothing_and_starts_no_taichi():
    code = ("import sys, tongue_ti; "
            "print('taichi' in sys.modules, tongue_ti.runtime.is_initialized(), end='')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=_clean_env())
    assert out.stdout == "False False"
    assert out.stderr == ""


def test_init_prints_nothing():
    code = ("import tongue_ti, io, contextlib; tongue_ti.init('cpu'); "
            "import taichi as ti; print(ti.lang.impl.current_cfg().default_fp, end='')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=_clean_env())
    assert out.stdout == "f64"
    assert out.stderr == ""


def test_init_is_guarded():
    arch = tongue_ti.init("cpu")  # already initialised by the fixture: a no-op
    assert arch == tongue_ti.init("cpu")
    with pytest.raises(RuntimeError, match="already ran"):
        tongue_ti.init("cpu", debug=True)
    with pytest.raises(ValueError, match="arch"):
        tongue_ti.runtime.init("tpu")


def test_cache_dir_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert tongue_ti.runtime.cache_dir() == tmp_path / "tongue_ti" / "taichi"


def test_a_stale_taichi_cache_lock_is_removed(tmp_path):
    # a process killed while Taichi held its cache lock leaves it behind: every later process
    # then warned on stderr and recompiled the kernel; a recent lock may be a live one: kept
    import os
    import time

    from tongue_ti import runtime

    lock = tmp_path / "ticache.lock"
    lock.write_text("")
    assert not runtime.clear_stale_cache_lock(tmp_path) and lock.exists()
    old = time.time() - runtime.STALE_CACHE_LOCK_S - 60
    os.utime(lock, (old, old))
    assert runtime.clear_stale_cache_lock(tmp_path) and not lock.exists()
    assert not runtime.clear_stale_cache_lock(tmp_path)  # nothing to remove


def test_model_params_validate():
    p = tongue_ti.ModelParams()
    assert p.nu == 0.49 and p.E_passive_pa == 12250.0 and p.E_max_pa == 100000.0
    with pytest.raises(ValueError, match="nu"):
        tongue_ti.ModelParams(nu=0.5)
    with pytest.raises(ValueError, match="thickness_mm"):
        tongue_ti.ModelParams(thickness_mm=-1.0)
    with pytest.raises(KeyError, match="is not a model parameter"):
        p.replace(youngs=1.0)
    for bad in (0.0, -1.0, 5.0, float("nan")):
        with pytest.raises(ValueError, match=r"stiffening_exponent=.*; allowed: \(0, 4\]"):
            tongue_ti.ModelParams(stiffening_exponent=bad)


def test_stiffening_law_meets_the_paper_band_for_the_main_muscles():
    # §2.2.3: E_max at F_sat = 2.8 N for GGp, and 40–75 kPa at the speech forces 0.5–1.5 N;
    # GGa and STY share GGp's F_sat, HG saturates at the paper's 0.8 N (above 75 kPa from 0.48 N)
    p = tongue_ti.ModelParams()

    def E(muscle, force_n, exponent=p.stiffening_exponent):
        F_sat = p.F_sat_n[MUSCLES.index(muscle)]
        return p.E_passive_pa + (p.E_max_pa - p.E_passive_pa) * min(1.0, force_n / F_sat) ** exponent

    for m in ("GGp", "GGa", "STY"):
        assert 40e3 <= E(m, 0.5) and E(m, 1.5) <= 75e3, m
    assert E("GGp", 0.5, exponent=1.0) < 40e3  # why not the linear law: 28 kPa at 0.5 N
    assert p.F_sat_n[MUSCLES.index("HG")] == 0.8 and E("HG", 0.5) > 75e3


def test_static_solve_rejects_bad_input():
    import numpy as np

    from tongue_ti import fem

    nodes = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    quads = np.array([[0, 1, 2, 3]])
    f = np.zeros((4, 2))
    with pytest.raises(ValueError, match="nu"):
        fem.static_solve(nodes, quads, 1e4, 0.5, 1.0, [0, 1], f)
    with pytest.raises(ValueError, match="E_pa"):
        fem.static_solve(nodes, quads, -1.0, 0.3, 1.0, [0, 1], f)
    with pytest.raises(ValueError, match="quads"):
        fem.static_solve(nodes, quads + 4, 1e4, 0.3, 1.0, [0, 1], f)
    with pytest.raises(ValueError, match="non-finite"):
        fem.static_solve(nodes, quads, 1e4, 0.3, 1.0, [0, 1], f + np.nan)
    with pytest.raises(ValueError, match="Jacobian"):
        fem.static_solve(nodes, quads[:, ::-1], 1e4, 0.3, 1.0, [0, 1], f)


def _import_graph():
    """{module: modules of tongue_ti it imports}, from every relative import of its source,
    at the top level and inside functions alike."""
    import ast
    from pathlib import Path

    root = Path(tongue_ti.__file__).resolve().parent
    modules = {}
    for f in root.rglob("*.py"):
        parts = list(f.relative_to(root.parent).with_suffix("").parts)
        package = parts[:-1]
        if parts[-1] == "__init__":
            parts = package = parts[:-1]
        modules[".".join(parts)] = (f, package)
    graph = {}
    for name, (f, package) in modules.items():
        graph[name] = set()
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.ImportFrom) or not node.level:
                continue
            base = package[:len(package) - node.level + 1]
            target = ".".join(base + ([node.module] if node.module else []))
            targets = [target] if node.module else [f"{target}.{a.name}" for a in node.names]
            graph[name] |= {t for t in targets if t in modules and t != name}
    return graph


def test_the_package_has_no_import_cycle():
    graph = _import_graph()
    assert "tongue_ti.simulate" in graph and graph["tongue_ti.simulate"]  # the walk found imports
    state = {}  # 1: on the current path, 2: done

    def visit(module, path):
        state[module] = 1
        for other in sorted(graph[module]):
            assert state.get(other) != 1, "import cycle: " + " -> ".join(path + [other])
            if other not in state:
                visit(other, path + [other])
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert "tongue_ti.paper" not in graph["tongue_ti.config"]


def test_the_old_import_paths_still_work():
    from tongue_ti import paper, simulate  # noqa: F401  (the package exports simulate(); the module:)
    import importlib

    S = importlib.import_module("tongue_ti.simulate")
    for name in ("Simulator", "SimulationDiverged", "SimulationInterrupted", "Equilibrium",
                 "equilibria", "equilibrium", "simulate", "simulate_batch", "solver_stats",
                 "single_muscle_equilibria", "_mesh_arrays", "_mesh_quality", "_check_dt",
                 "EQUILIBRIUM_DT_S", "EQUILIBRIUM_TOL_MM_S", "DT_RANGE_S", "SETTLED"):
        assert hasattr(S, name), name
    assert S.Simulator is importlib.import_module("tongue_ti.engine").Simulator
    assert all(hasattr(paper, name) for name in paper.__all__)
    assert paper.claims is importlib.import_module("tongue_ti.judges").claims
    from tongue_ti.calibration import SILENT_FRACTION
    from tongue_ti.kernels.state import MuscleArrays  # noqa: F401

    assert SILENT_FRACTION == 1.1
