"""Package contract: a silent, allocation-free import and one guarded ti.init."""
import subprocess
import sys

import pytest

import tongue_ti
from tongue_ti.model.muscles import MUSCLES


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

    from tongue_ti.model import fem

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
    assert "tongue_ti.engine.simulate" in graph and graph["tongue_ti.engine.simulate"]  # the walk found imports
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
    assert "tongue_ti.paper" not in graph["tongue_ti.engine.config"]


def test_the_old_import_paths_still_work():
    import importlib

    from tongue_ti import paper

    assert all(hasattr(paper, name) for name in paper.__all__)
    assert paper.claims is importlib.import_module("tongue_ti.paper.judges").claims
    from tongue_ti.studies.calibration import SILENT_FRACTION
    from tongue_ti.kernels.state import MuscleArrays  # noqa: F401

    assert SILENT_FRACTION == 1.1


def _sections(obj):
    doc = obj.__doc__ or ""
    return {name for name in ("Parameters", "Returns", "Raises")
            if f"{name}\n" in doc and f"{'-' * len(name)}" in doc}


def test_the_public_api_is_there_and_documented():
    from tongue_ti import engine
    from tongue_ti.engine.simulate import RunSpec, equilibria

    assert len(set(tongue_ti.__all__)) == len(tongue_ti.__all__)
    for name in tongue_ti.__all__:
        obj = getattr(tongue_ti, name)
        if name == "__version__":
            assert isinstance(obj, str) and obj.count(".") == 2
            continue
        assert (obj.__doc__ or "").strip(), f"tongue_ti.{name} has no docstring"
    assert {"RunSpec", "simulate", "simulate_batch", "equilibrium",
            "SimulationResult"} <= set(tongue_ti.__all__)
    assert tongue_ti.RunSpec is RunSpec and tongue_ti.Simulator is engine.Simulator
    # numpydoc sections on the run API
    want = {RunSpec: {"Parameters"}, RunSpec.from_any: {"Parameters", "Returns", "Raises"},
            RunSpec.from_kwargs: {"Parameters", "Returns"}, RunSpec.as_kwargs: {"Returns"},
            tongue_ti.simulate: {"Parameters", "Returns", "Raises"},
            tongue_ti.simulate_batch: {"Parameters", "Returns", "Raises"},
            tongue_ti.equilibrium: {"Parameters", "Returns", "Raises"},
            equilibria: {"Parameters", "Returns", "Raises"},
            engine.SettleSettings: {"Parameters"},
            engine.Simulator: {"Parameters", "Raises"},
            engine.Simulator.set_schedule: {"Parameters"},
            engine.Simulator.set_positions: {"Parameters"},
            engine.Simulator.resize_records: {"Parameters"},
            engine.Simulator.run: {"Parameters", "Raises"},
            engine.Simulator.failures: {"Parameters", "Returns"},
            engine.Simulator.raise_on_failure: {"Parameters", "Raises"},
            engine.Simulator.settle: {"Parameters", "Returns", "Raises"},
            engine.Simulator.penetration_mm: {"Parameters", "Returns"},
            engine.Simulator.result: {"Parameters", "Returns", "Raises"},
            engine.solver_stats: {"Parameters", "Returns"},
            engine.mesh_key: {"Parameters", "Returns"},
            engine.prepared_mesh: {"Parameters", "Returns"}}
    for obj, sections in want.items():
        assert sections <= _sections(obj), (obj.__qualname__, sections - _sections(obj))


def test_run_specs_convert_at_the_door():
    from tongue_ti import RunSpec, Timing
    from tongue_ti.errors import InputTypeError, UnknownNameError

    spec = RunSpec.from_kwargs("iki", palate=False, timing_ms={"hold": 60}, E_max_pa=1.2e5)
    assert spec == RunSpec("iki", palate=False, timing_ms={"hold": 60},
                           overrides={"E_max_pa": 1.2e5})
    assert RunSpec.from_any(spec) is spec and RunSpec.from_any("aka") == RunSpec("aka")
    assert RunSpec.from_any(spec.as_kwargs()) == spec
    motion = dict(jaw_deg=None, hyoid_mm=None, lip_protrusion_mm=None, lip_rotation_deg=None,
                  motion_knots=None, motion_ramp="linear")
    assert spec.as_kwargs() == dict(sequence="iki", dt_s=None, palate=False, targets=None,
                                    timing_ms={"hold": 60}, model=None, k_target=None,
                                    **motion, E_max_pa=1.2e5)
    assert set(RunSpec.keywords()) == {"dt_s", "palate", "targets", "timing_ms", "model",
                                       "k_target", *motion}
    # a dict key that is no simulate() keyword is a model parameter, as in simulate(**kw)
    assert RunSpec.from_any({"sequence": "aka", "overrides": 1}).overrides == {"overrides": 1}
    with pytest.raises(UnknownNameError, match="has no 'sequence' key"):
        RunSpec.from_any({"seq": "aka"})
    with pytest.raises(TypeError, match="a sequence string, a dict or a RunSpec"):
        RunSpec.from_any(("aka",))
    with pytest.raises(InputTypeError, match="is a single RunSpec"):
        tongue_ti.simulate_batch(spec)
    with pytest.raises(UnknownNameError, match="model parameter='stiffness'"):
        tongue_ti.simulate_batch([RunSpec("aka", overrides={"stiffness": 3})])
    with pytest.raises(InputTypeError, match="palate='yes'"):
        tongue_ti.simulate_batch([RunSpec("aka", palate="yes", timing_ms=Timing())])


def test_simulate_simulate_batch_and_equilibrium_behave_as_documented():
    import numpy as np

    from tongue_ti import Equilibrium, RunSpec, SimulationResult
    from tongue_ti.engine.simulate import EQUILIBRIUM_TOL_MM_S, RECORD_INTERVAL_S

    short = dict(dt_s=1e-3, timing_ms={"hold": 60, "k_hold": 60})
    alone = tongue_ti.simulate("aka", **short)
    batch = tongue_ti.simulate_batch([RunSpec.from_kwargs("aka", **short),
                                      dict(sequence="aka", **short), "iki"])
    assert len(batch) == 3 and all(isinstance(r, SimulationResult) for r in batch)
    arrays = ("time_s", "nodes_mm", "muscle_force_n", "contact_force_n", "penetration_mm",
              "youngs_modulus_pa", "lambda_mm", "palate_distance_mm")
    for r in batch[:2]:  # each the run it gives alone, bit for bit, whatever the spec's form
        for a in arrays:
            assert np.array_equal(getattr(r, a), getattr(alone, a), equal_nan=True), a
        assert r.config == alone.config and r.stats == alone.stats
    T = int(round(0.24 / RECORD_INTERVAL_S)) + 1  # 60 + 30 + 60 + 30 + 60 ms
    n, e = alone.nodes_mm.shape[1], alone.youngs_modulus_pa.shape[1]
    assert alone.time_s.shape == (T,) and alone.time_s[1] == RECORD_INTERVAL_S
    assert alone.nodes_mm.shape == (T, n, 2) and alone.muscle_force_n.shape == (T, 7)
    assert alone.lambda_mm.shape == (T, 7) and alone.contact_force_n.shape == (T, n)
    assert e == 192 and alone.dt_s == 1e-3 and alone.sequence == "aka" and alone.palate
    assert alone.config["sequence"] == "aka" and alone.config["timing_ms"]["k_hold_ms"] == 60
    assert alone.stats["steps"] == 240 and not alone.partial
    assert {"worst_jacobian_ratio", "start_residual_speed_mm_s"} <= set(alone.stats)
    assert batch[2].sequence == "iki" and batch[2].time_s[-1] == 0.46  # Table I
    # from the settled V1 posture: the first record is [a]'s equilibrium
    eq = tongue_ti.equilibrium("a")
    assert isinstance(eq, Equilibrium) and eq.target == "a" and eq.palate
    assert eq.residual_speed_mm_s < EQUILIBRIUM_TOL_MM_S and eq.nodes_mm.shape == (n, 2)
    assert np.array_equal(alone.nodes_mm[0], eq.nodes_mm)
    assert alone.stats["start_residual_speed_mm_s"] == eq.residual_speed_mm_s


def test_the_simulator_reads_its_records_back():
    import numpy as np

    from tongue_ti import Simulator, TongueModel
    from tongue_ti.engine import SettleSettings

    model = TongueModel.default()
    sim = Simulator(model, batch=2, n_records=11)
    rest = model.muscles.rest_lambda_mm()
    for b in range(2):
        sim.set_schedule(b, [0.0, 0.01], [rest * 1.1, rest * (1.0 - 0.05 * b)])
    with pytest.raises(RuntimeError, match="nothing has run yet"):
        sim.result(0)
    sim.run(10, 1e-3, end_steps=[10, 4])
    r = sim.result(1, sequence="test", config={"x": 1}, stats={"extra": 2.0})
    assert r.time_s.shape == (5,) and r.nodes_mm.shape == (5, model.mesh.n_nodes, 2)
    assert np.array_equal(r.nodes_mm, sim.state.rec_x[1, :5])
    assert np.allclose(r.lambda_mm[-1], rest * 1.1 + 0.4 * (rest * 0.95 - rest * 1.1))
    assert r.sequence == "test" and r.config == {"x": 1} and list(r.stats)[-1] == "extra"
    assert r.stats["steps"] == 4 and sim.result(0).stats["steps"] == 10
    assert np.array_equal(sim.penetration_mm(0)[sim.state.contact.con_node], sim.state.pen[0])
    with pytest.raises(IndexError):
        sim.result(2)
    with pytest.raises(TypeError):
        sim.settle(np.array([rest, rest]), tolerance=1.0)
    assert SettleSettings().cache_key() == (1e-3, 0.05)


def test_a_renamed_model_parameter_warns_and_still_works():
    from tongue_ti.model import ModelParams

    with pytest.warns(DeprecationWarning, match="step_solver"):
        params = ModelParams().replace(time_step="newton")
    assert params.step_solver == "newton"
