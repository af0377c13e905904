"""Issue 27, items 2–5: no silently wrong result.

2. a loop too small to orient is "none"; 3. solver tolerances outside a sound range are refused,
and a run whose CG solves missed their tolerance is not ``ok``; 4. every model parameter is
finite and in range; 5. a saved result whose arrays do not fit is refused on load."""
import math
from dataclasses import fields

import numpy as np
import pytest

import tongue_ti
from tongue_ti import cli
from tongue_ti.errors import InputError
from tongue_ti.model import PARAM_RANGES, ModelParams
from tongue_ti.engine.results import LOOP_MIN_AREA_MM2, LOOP_MIN_EXTENT_MM, SimulationResult

N_NODES, N_ELEMENTS, T = 221, 192, 50
TRACKED = (125, 112, 99, 86)
# tiny runs: 1 ms step, 40 ms holds
QUICK = dict(timing_ms={"hold": 40, "k_hold": 40}, dt_s=1e-3)


def synthetic(radius_mm=2.0, turns=1.0, T=T):
    """A result whose tracked nodes go round a circle of ``radius_mm`` counter-clockwise
    (``turns`` < 0: clockwise); the other arrays zeros of the right shapes."""
    t = np.arange(T) * 1e-3
    phi = 2 * np.pi * turns * np.arange(T) / T
    nodes = np.zeros((T, N_NODES, 2))
    for j, n in enumerate(TRACKED):
        nodes[:, n, 0] = 80 + 5 * j + radius_mm * np.cos(phi)
        nodes[:, n, 1] = 40 + radius_mm * np.sin(phi)
    return SimulationResult(time_s=t, nodes_mm=nodes, muscle_force_n=np.zeros((T, 7)),
                            contact_force_n=np.zeros((T, N_NODES)),
                            penetration_mm=np.zeros((T, N_NODES)),
                            youngs_modulus_pa=np.full((T, N_ELEMENTS), 12250.0),
                            lambda_mm=np.ones((T, 7)), tracked_nodes=TRACKED, dt_s=1e-3,
                            sequence="aka", config={"params": {"cg_tol": 1e-3}},
                            stats={"worst_cg_residual": 1e-4},
                            palate_distance_mm=np.full(T, np.nan))


# -- 2. loop orientation -----------------------------------------------------------------------
def test_a_loop_too_small_to_orient_has_no_orientation():
    big = synthetic(2.0)
    assert big.signed_loop_area_mm2()[0] == pytest.approx(np.pi * 4, rel=0.01)
    assert big.loop_orientation() == ["counter-clockwise"] * 4
    assert synthetic(2.0, turns=-1.0).loop_orientation() == ["clockwise"] * 4
    # the issue's case: paths of 0.3 µm, area ~1e-9 mm², were "counter-clockwise"
    assert synthetic(1.5e-4).loop_orientation() == ["none"] * 4
    # just below and above the area threshold (extent 0.25 mm, above LOOP_MIN_EXTENT_MM)
    r = math.sqrt(LOOP_MIN_AREA_MM2 / np.pi)
    assert 2 * r > LOOP_MIN_EXTENT_MM
    assert synthetic(0.97 * r).loop_orientation() == ["none"] * 4
    assert synthetic(1.03 * r).loop_orientation() == ["counter-clockwise"] * 4
    # a path that does not move at all (area exactly 0, once "clockwise")
    assert synthetic(0.0).loop_orientation() == ["none"] * 4
    # a node that moves back and forth along a line of 0.09 mm (below LOOP_MIN_EXTENT_MM)
    still = synthetic(2.0)
    still.nodes_mm[:, list(TRACKED)] = still.nodes_mm[:1, list(TRACKED)]
    still.nodes_mm[:, TRACKED[0], 1] += 0.9 * LOOP_MIN_EXTENT_MM * np.sin(np.linspace(0, np.pi, T))
    assert still.loop_orientation() == ["none"] * 4
    assert synthetic(1.5e-4).summary_row()["node1_loop"] == "none"


def test_the_stability_map_counts_an_unoriented_loop_as_uncertain_not_unmeasured():
    # a "none" loop keeps its area's sign in the stability grid, where neighbourhood_share
    # bounds it as uncertain (the edge band), as it did before "none" existed
    from tongue_ti.studies.stability import StabilityGrid, StabilityMap

    grid = StabilityGrid.centred(3, 0.05)
    rows = []
    for k, (b, s) in enumerate(grid.points()):
        loop, area = ("none", -0.01) if k == 1 else ("clockwise", -3.0)
        rows.append({"sequence": "iki", "balance": b, "strength": s, "status": "ok", "error": "",
                     "node3_loop": loop, "node3_loop_area_mm2": area,
                     "node3_forward_slide_mm": 0.1})
    smap = StabilityMap(sequence="iki", target_name="k_front", grid=grid, rows=rows,
                        base_lambda_mm=np.zeros(7), rest_lambda_mm=np.ones(7), dt_s=5e-4)
    assert (smap.orientation() == -1).all()
    share = smap.share()
    assert share["measured"] == 9 and share["uncertain"] == 1


# -- 3. a solver that did not solve -------------------------------------------------------------
@pytest.mark.parametrize("name, value", [("cg_tol", 1), ("cg_tol", 10), ("cg_tol", 1e6),
                                         ("cg_tol", 0.0), ("newton_tol_mm", 0.5),
                                         ("newton_tol_mm", 0.0)])
def test_unsound_solver_tolerances_are_refused(name, value, capsys):
    with pytest.raises(InputError) as err:
        ModelParams(**{name: value})
    assert err.value.parameter == name and str(PARAM_RANGES[name]) in str(err.value)
    code = cli.main(["simulate", "aka", "--set", f"{name}={value}"])
    line = capsys.readouterr().err
    assert code == 2, line
    assert f"{name}={float(value)!r} is out of range" in line and str(PARAM_RANGES[name]) in line


def test_a_run_whose_cg_solves_missed_their_tolerance_is_not_ok():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rows = tongue_ti.sweep({"sequence": "aka", "timing": {"hold": 40, "k_hold": 40},
                                "solver": {"dt_s": 1e-3}}, ["max_cg_iterations=1,400"])
    starved, normal = rows
    assert normal["status"] == "ok" and normal["ok"] is True
    assert starved["status"] == "warning" and starved["ok"] is False
    assert "CG solves stopped above cg_tol=0.001" in starved["warning"]
    assert "max_cg_iterations=1" in starved["warning"]
    run = tongue_ti.simulate("aka", max_cg_iterations=1, **QUICK)
    assert not run.cg_residual_met and not run.ok
    assert run.stats["worst_cg_residual"] > 1e-3
    assert any("cg_tol" in w for w in run.quality_warnings())


# -- 4. every model parameter finite and in range -----------------------------------------------
def test_every_numeric_parameter_has_a_range_and_its_default_lies_in_it():
    numeric = [f.name for f in fields(ModelParams)
               if isinstance(f.default, (int, float, tuple)) and not isinstance(f.default, bool)]
    assert sorted(numeric) == sorted(PARAM_RANGES)
    d = ModelParams()
    for name, allowed in PARAM_RANGES.items():
        values = getattr(d, name)
        for v in values if isinstance(values, tuple) else (values,):
            assert allowed.contains(v), name


def _outside(allowed):
    return [float("inf"), float("nan"), -float("inf"), allowed.hi * 10 + 1, allowed.lo - 1,
            *([allowed.lo] if allowed.lo_open else []), *([allowed.hi] if allowed.hi_open else [])]


@pytest.mark.parametrize("name", sorted(PARAM_RANGES))
def test_every_parameter_outside_its_range_is_refused_naming_it(name):
    allowed = PARAM_RANGES[name]
    for value in _outside(allowed):
        if name == "F_sat_n":
            kw, named = {name: (2.8, 2.8, 0.8, 2.8, 1.0, 1.0, value)}, "F_sat_n[VERT]"
        else:
            kw, named = {name: value}, name
        whole = isinstance(ModelParams.__dataclass_fields__[name].default, int)
        if whole and math.isfinite(value):
            value = kw[name] = int(value) if value == int(value) else value
        with pytest.raises(InputError) as err:
            ModelParams(**kw)
        assert err.value.parameter == named, (name, value, str(err.value))
        assert str(allowed) in str(err.value)


@pytest.mark.parametrize("kw", [dict(E_max_pa=float("inf")),
                                dict(rayleigh_alpha_per_s=float("inf")), dict(density_kg_m3=1e300)])
def test_the_issues_parameters_are_refused_before_any_run(kw, monkeypatch):
    # "element 180 is crushed or inverted" (inf) and a frozen run with ok=True (1e300): now
    # refused before a kernel is launched, by the check the CLI's --set goes through as well
    from tongue_ti.kernels.state import BatchState

    def no_run(*a, **k):
        raise AssertionError("a kernel was launched")

    monkeypatch.setattr(BatchState, "run", no_run)
    (name, value), = kw.items()
    with pytest.raises(InputError) as err:
        tongue_ti.simulate_batch([dict(sequence="aka", **kw)])
    assert err.value.parameter == name and str(PARAM_RANGES[name]) in str(err.value)
    with pytest.raises(InputError):
        tongue_ti.simulate("aka", **kw)


def test_the_cli_and_the_api_share_one_range_check(capsys):
    with pytest.raises(InputError) as err:
        ModelParams(density_kg_m3=1e300)
    assert cli.main(["simulate", "aka", "--set", "density_kg_m3=1e300"]) == 2
    assert capsys.readouterr().err.strip() == f"tongue-ti simulate: error: {err.value}"
    assert cli.main(["simulate", "aka", "--set", "E_max_pa=1e5", "--set", "E_passive_pa=2e5"]) == 2
    assert "E_max_pa=100000.0 is out of range; allowed: a modulus above E_passive_pa" \
        in capsys.readouterr().err


# -- 5. a saved result is checked on load -------------------------------------------------------
def _tampered(tmp_path, **changes):
    path = tmp_path / "r.npz"
    synthetic().save(path)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(changes)
    np.savez(path, **arrays)
    return path


def test_a_saved_result_loads_back_exactly(tmp_path):
    r = synthetic()
    r.save(tmp_path / "r.npz")
    back = SimulationResult.load(tmp_path / "r.npz")
    assert np.array_equal(back.nodes_mm, r.nodes_mm) and back.tracked_nodes == TRACKED
    assert np.array_equal(back.palate_distance_mm, r.palate_distance_mm, equal_nan=True)


@pytest.mark.parametrize("changes, words", [
    # the issue's two files: 10 force rows for the records (ok=True, wrong peak forces) and a
    # NaN time (summary_row raised "cannot convert float NaN to integer")
    (dict(muscle_force_n=np.zeros((10, 7))), "muscle_force_n of shape (10, 7): expected (50, 7)"),
    (dict(time_s=np.r_[np.nan, np.arange(1, T) * 1e-3]),
     "non-finite values in time_s (1 of 50)"),
    (dict(nodes_mm=np.zeros((T, N_NODES, 3))), "nodes_mm of shape (50, 221, 3)"),
    (dict(nodes_mm=np.zeros((T - 1, N_NODES, 2))), "nodes_mm of shape (49, 221, 2)"),
    (dict(contact_force_n=np.zeros((T, 200))), "contact_force_n of shape (50, 200)"),
    (dict(penetration_mm=np.zeros(T)), "penetration_mm of shape (50,)"),
    (dict(lambda_mm=np.zeros((T, 6))), "lambda_mm of shape (50, 6)"),
    (dict(youngs_modulus_pa=np.zeros(T)), "youngs_modulus_pa of shape (50,)"),
    (dict(palate_distance_mm=np.zeros(T + 1)), "palate_distance_mm of shape (51,)"),
    (dict(palate_distance_mm=np.full(T, np.inf)), "infinite or non-numeric values in palate"),
    (dict(penetration_mm=np.full((T, N_NODES), np.inf)), "non-finite values in penetration_mm"),
    (dict(lambda_mm=np.full((T, 7), "x")), "non-numeric values in lambda_mm (dtype <U1)"),
    (dict(time_s=np.zeros(T)), "time_s that does not increase"),
    (dict(time_s=np.zeros(0)), "time_s of shape (0,)"),
])
def test_a_result_file_whose_arrays_do_not_fit_is_refused(tmp_path, changes, words):
    path = _tampered(tmp_path, **changes)
    with pytest.raises(InputError) as err:
        SimulationResult.load(path)
    assert words in str(err.value), str(err.value)
    assert "SimulationResult.load path" in str(err.value)


def test_a_result_file_with_bad_tracked_nodes_or_dt_is_refused(tmp_path):
    import json

    for key, value, words in (("tracked_nodes", [1, 2, 3], "tracked_nodes [1, 2, 3]"),
                              ("tracked_nodes", [1, 2, 3, 999], "in [0, 221)"),
                              ("dt_s", -1.0, "dt_s=-1.0")):
        path = tmp_path / "r.npz"
        synthetic().save(path)
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(str(arrays["meta"]))
        meta[key] = value
        arrays["meta"] = np.array(json.dumps(meta))
        np.savez(path, **arrays)
        with pytest.raises(InputError) as err:
            SimulationResult.load(path)
        assert words in str(err.value), str(err.value)
