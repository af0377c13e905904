"""Configuration files and exports, on a synthetic result (no simulation: fast)."""
import math
import os
import sys
from dataclasses import asdict

import numpy as np
import pytest

from tongue_ti import ModelParams, SimulationResult, Timing
from tongue_ti.engine import config as cfgmod
from tongue_ti.engine import sweep_axes
from tongue_ti.engine.config import tomllib  # tomli on Python 3.10
from tongue_ti.engine import export
from tongue_ti.engine.config import Config, ConfigError
from tongue_ti.model.control import load_targets
from tongue_ti.model import TongueModel
from tongue_ti.model.muscles import MUSCLES


def synthetic_result(T=41, dt_s=5e-4, seed=1):
    """A SimulationResult with the default mesh's shapes, a contact interval and random data."""
    model = TongueModel.default()
    mesh = model.mesh
    rng = np.random.default_rng(seed)
    t = np.arange(T) * 1e-3
    nodes = mesh.nodes[None] + rng.normal(0, 0.3, (T, mesh.n_nodes, 2)).cumsum(axis=0) * 0.1
    pen = np.zeros((T, mesh.n_nodes))
    pen[10:25, mesh.dorsal_nodes[5]] = rng.uniform(1e-3, 0.05, 15)
    cf = 60 * pen ** 0.8
    targets = {n: v.tolist() for n, v in load_targets().items()}
    config = {"sequence": "aka", "k_target": "k_back", "dt_s": dt_s, "palate": True,
              "timing_ms": asdict(Timing()), "targets": targets,
              "params": {**asdict(ModelParams()), "F_sat_n": list(ModelParams().F_sat_n)}}
    return SimulationResult(
        time_s=t, nodes_mm=nodes, muscle_force_n=rng.uniform(0, 2, (T, 7)),
        contact_force_n=cf, penetration_mm=pen,
        youngs_modulus_pa=rng.uniform(1.2e4, 1e5, (T, mesh.n_elements)),
        lambda_mm=rng.uniform(20, 90, (T, 7)), tracked_nodes=model.tracked_nodes, dt_s=dt_s,
        sequence="aka", palate=True, config=config, stats={"steps": 40, "cg_iterations": 123})


ARRAYS = ("time_s", "nodes_mm", "muscle_force_n", "contact_force_n", "penetration_mm",
          "youngs_modulus_pa", "lambda_mm")


# ------------------------------------------------------------------------------------------
# exports
# ------------------------------------------------------------------------------------------
def test_npz_round_trip_is_exact(tmp_path):
    r = synthetic_result()
    r.nodes_mm[3, 7] = [np.nextafter(1.0, 2.0), 1e-300]  # values a text format would round
    r.save(tmp_path / "r.npz")
    back = SimulationResult.load(tmp_path / "r.npz")
    for name in ARRAYS:
        a, b = getattr(r, name), getattr(back, name)
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b), name
    assert back.tracked_nodes == tuple(r.tracked_nodes) and back.dt_s == r.dt_s
    assert (back.sequence, back.palate, back.config, back.stats) == (
        r.sequence, r.palate, r.config, r.stats)
    assert back.summary_row() == r.summary_row()
    assert back.closure_s == r.closure_s


def test_csv_columns_units_and_values(tmp_path):
    r = synthetic_result()
    path = r.to_csv(tmp_path / "aka.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header[:3] == ["time_s", "node1_x_mm", "node1_y_mm"]
    assert header[7:9] == ["node4_x_mm", "node4_y_mm"]
    assert [f"{m}_force_n" for m in MUSCLES] == header[9:16]
    assert [f"{m}_lambda_mm" for m in MUSCLES] == header[16:23]
    assert header[-3:] == ["contact_force_n", "max_penetration_mm", "in_contact"]
    cols = export.read_csv(path)
    p = r.tracked_path_mm()
    assert np.array_equal(cols["time_s"], r.time_s)
    assert np.array_equal(cols["node3_y_mm"], p[:, 2, 1])  # repr: exact
    assert np.array_equal(cols["STY_force_n"], r.muscle_force_n[:, 3])
    assert np.allclose(cols["contact_force_n"], r.contact_force_n.sum(axis=1))
    assert cols["in_contact"].sum() == 15
    assert [f.name for f in tmp_path.iterdir()] == ["aka.csv"]  # no temporary left


def test_ema_export_and_resampling(tmp_path):
    r = synthetic_result()
    path = r.to_ema_csv(tmp_path / "aka_ema.csv")
    text = path.read_text()
    assert "# sample_rate_hz: 1000" in text and "T1 = node 1" in text
    rec = export.read_ema_csv(path)
    assert rec.sensors == ("T1", "T2", "T3", "T4") and rec.sample_rate_hz == 1000
    assert np.array_equal(rec.positions_mm, r.tracked_path_mm())
    assert rec.meta["sequence"] == "aka"
    # resampled to 250 Hz: the samples at common times equal the original records
    rec250 = export.read_ema_csv(r.to_ema_csv(tmp_path / "aka_250.csv", sample_rate_hz=250))
    assert rec250.sample_rate_hz == 250
    assert np.allclose(np.diff(rec250.time_s), 0.004)
    assert np.allclose(rec250.sensor_mm("T2"), r.tracked_path_mm()[::4, 1])
    with pytest.raises(ValueError, match="sample_rate_hz"):
        export.ema_recording(r, sample_rate_hz=float("nan"))


def test_vtk_series_and_xdmf_through_meshio(tmp_path):
    meshio = pytest.importorskip("meshio")
    r = synthetic_result()
    pvd = r.to_vtk(tmp_path, every=10)
    frames = sorted(tmp_path.glob("aka_*.vtu"))
    assert pvd.name == "aka.pvd" and len(frames) == 5  # records 0, 10, 20, 30, 40
    assert pvd.read_text().count("<DataSet") == 5 and 'timestep="0.03"' in pvd.read_text()
    m = meshio.read(frames[2])
    assert np.allclose(m.points[:, :2], r.nodes_mm[20]) and np.all(m.points[:, 2] == 0)
    assert m.cells_dict["quad"].shape == (192, 4)
    assert np.allclose(m.point_data["displacement_mm"][:, :2], r.nodes_mm[20] - r.nodes_mm[0])
    assert np.allclose(m.cell_data["youngs_modulus_pa"][0], r.youngs_modulus_pa[20])
    x = r.to_xdmf(tmp_path / "aka.xdmf", every=20)
    reader = meshio.xdmf.TimeSeriesReader(str(x))
    points, _ = reader.read_points_cells()
    assert reader.num_steps == 3
    t, point_data, _ = reader.read_data(2)
    assert t == pytest.approx(0.04)
    assert np.allclose(points[:, :2] + point_data["displacement_mm"][:, :2], r.nodes_mm[40])
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".")]


def test_vtk_without_meshio_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "meshio", None)  # import meshio now fails
    with pytest.raises(export.MissingDependency, match=r"pip install 'tongue_ti\[export\]'"):
        synthetic_result().to_vtk(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_output_stage_is_all_or_nothing(tmp_path):
    with pytest.raises(RuntimeError):
        with export.OutputStage() as stage:
            stage.path(tmp_path / "a.csv").write_text("a")
            stage.path(tmp_path / "b.npz").write_text("b")
            raise RuntimeError("disk full")
    assert list(tmp_path.iterdir()) == []
    with export.OutputStage() as stage:
        tmp = stage.path(tmp_path / "a.csv")
        assert tmp.suffix == ".csv" and tmp.parent == tmp_path  # numpy/matplotlib see the suffix
        tmp.write_text("a")
    assert [f.name for f in tmp_path.iterdir()] == ["a.csv"]
    assert (tmp_path / "a.csv").stat().st_mode & 0o044  # not mkstemp's private 0600


def test_summary_row_measures():
    r = synthetic_result()
    row = r.summary_row()
    assert row["closure_onset_ms"] == pytest.approx(10.0) and row["closure_release_ms"] == pytest.approx(24.0)
    assert row["node3_forward_slide_mm"] == pytest.approx(-row["node3_slide_x_mm"])
    # (a random walk: its loops may be too small to orient, results.LOOP_MIN_AREA_MM2)
    assert row["node1_loop"] == r.loop_orientation()[0]
    assert row["node1_loop"] in ("clockwise", "counter-clockwise", "none")
    assert set(f"{m}_peak_force_n" for m in MUSCLES) <= set(row)
    assert row["max_penetration_mm"] == pytest.approx(r.penetration_mm.max())


# ------------------------------------------------------------------------------------------
# configuration
# ------------------------------------------------------------------------------------------
STUDY = """
sequence = "iki"
palate = false
[timing]
trans = 40
k_hold_ms = 80
[targets.k_front]
GGp = 25.0
[model]
E_max_pa = 1.2e5
F_sat_n = { HG = 1.0 }
[solver]
dt_s = 1e-3
max_cg_iterations = 300
"""


def test_study_file_sets_everything(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    kw = cfgmod.load_config(path)
    assert kw["sequence"] == "iki" and kw["palate"] is False
    assert kw["timing_ms"] == Timing(vc_transition_ms=40, cv_transition_ms=40, k_hold_ms=80)
    assert kw["E_max_pa"] == 1.2e5 and kw["dt_s"] == 1e-3 and kw["max_cg_iterations"] == 300
    assert kw["F_sat_n"] == (2.8, 2.8, 1.0, 2.8, 1.0, 1.0, 1.0)
    shipped = load_targets()["k_front"]
    assert kw["targets"]["k_front"]["GGp"] == 25.0
    assert kw["targets"]["k_front"]["STY"] == shipped[MUSCLES.index("STY")]  # kept
    cfgmod.validate_simulate_kwargs(kw)  # the whole set passes simulate's own checks
    # the file the CLI writes reads back to the same configuration
    cfg = cfgmod.read_config(path)
    again = Config.from_dict(tomllib.loads(cfg.to_toml("a header\nsecond line")))
    assert again == cfg


@pytest.mark.parametrize("text, match", [
    ("[model]\nE_maxx_pa = 1", r"unknown key 'E_maxx_pa' in \[model\].*valid: E_passive_pa, E_max_pa"),
    ("[model]\ndt_s = 1e-3", r"'dt_s' belongs in \[solver\]"),
    ("[timing]\nhodl = 3", r"unknown key 'hodl' in \[timing\].*valid: v1_hold_ms"),
    ("[targets.k_mid]\nGGp = 3", r"unknown key 'k_mid' in \[targets\].*k_back"),
    ("[targets.a]\nGGP = 3", r"unknown muscle 'GGP'.*valid: GGp, GGa"),
    ("sequense = 'aka'", r"unknown key 'sequense'.*valid: sequence, palate"),
    ("[model]\nE_max_pa = nan", r"not finite"),
    ("[model]\nE_max_pa = '1e5'", r"must be a number"),
    ("[solver]\nmax_cg_iterations = 2.5", r"whole number"),
    ("[solver]\ndt_s = 1", r"dt_s=1.0 is out of range; allowed: \[1e-05, 0.002\] s"),
    ("[model]\nnu = 0.5", r"nu=0.5 is out of range; allowed: \[0, 0.5\)"),
    ("palate = 'yes'", r"true or false"),
    ("[timing]\nhold = -1", r"finite duration >= 0"),
    ("[sweep]\nparams = ['k_back.GGp=1:2']", r"START:STOP:COUNT"),
])
def test_bad_configuration_is_named(text, match):
    with pytest.raises(ConfigError, match=match):
        Config.from_dict(tomllib.loads(text), source="study.toml")


def test_config_from_result_round_trip():
    r = synthetic_result(dt_s=1e-3)
    cfg = cfgmod.config_from_result(r.config)
    assert cfg.params["dt_s"] == 1e-3 and cfg.sequence == "aka"
    assert cfg.targets["k_back"]["GGp"] == load_targets()["k_back"][0]
    assert Config.from_dict(tomllib.loads(cfg.to_toml())) == cfg


def test_toml_writer_values():
    text = cfgmod.dumps_toml({"a": 1, "b": 1e-06, "c": "x\"y", "d": [1.0, 2.5], "e": True,
                              "t": {"u": {"v": 5.0}}})
    assert tomllib.loads(text) == {"a": 1, "b": 1e-06, "c": "x\"y", "d": [1.0, 2.5], "e": True,
                                   "t": {"u": {"v": 5.0}}}
    with pytest.raises(ConfigError):
        cfgmod.dumps_toml({"x": math.inf})


def test_sweep_axes():
    a = sweep_axes.parse_sweep_axis("k_back.GGp=-4:4:9")
    assert a.kind == "lambda_shift" and a.values == tuple(float(v) for v in range(-4, 5))
    assert a.column == "k_back.GGp_shift_mm"
    e = sweep_axes.parse_sweep_axis("E_max_pa=8e4:1.2e5:3")
    assert e.values == (8e4, 1e5, 1.2e5) and e.column == "E_max_pa"
    assert sweep_axes.parse_sweep_axis("timing.trans=20,40").values == (20.0, 40.0)
    assert sweep_axes.parse_sweep_axis("max_cg_iterations=100:300:3").values == (100, 200, 300)
    runs = cfgmod.sweep_runs(Config(sequence="aka"), ["k_back.GGp=-1:1:2", "k_back.backward=0,2"])
    assert len(runs) == 4
    base = load_targets()["k_back"]
    values, kw = runs[3]
    assert values == {"k_back.GGp_shift_mm": 1.0, "k_back.backward_shift_mm": 2.0}
    lam = kw["targets"]["k_back"]
    assert lam["GGp"] == pytest.approx(base[0] + 1 + 2) and lam["STY"] == pytest.approx(base[3] - 2)
    for bad, match in [("k_back.GGp", "expected"), ("k_back.GGp=1:2:x", "whole number"),
                       ("k_back.GGp=1:2:0", ">= 1"), ("k_back.GGp=1:2:1", "COUNT 1"),
                       ("k_bak.GGp=1", "unknown target"), ("E_max=1", "unknown"),
                       ("E_max_pa=1,,2", "no values"), ("E_max_pa=inf", "not finite"),
                       ("F_sat_n=1", "vector parameter")]:
        with pytest.raises(ConfigError, match=match):
            sweep_axes.parse_sweep_axis(bad)
    with pytest.raises(ConfigError, match=r"sweep point k_back.GGp_shift_mm=-40.*outside"):
        cfgmod.sweep_runs(Config(sequence="aka"), ["k_back.GGp=-40:0:2"])
