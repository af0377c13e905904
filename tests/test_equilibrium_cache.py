"""Settled postures are cached on disk, keyed by everything they depend on."""
import importlib

import numpy as np

import tongue_ti

sim_module = importlib.import_module("tongue_ti.simulate")


def test_equilibrium_round_trips_through_the_disk_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(sim_module, "_equilibrium_cache", {})
    model = tongue_ti.TongueModel.default()
    lam = model.muscles.rest_lambda_mm() * 0.97
    first = sim_module.equilibria([lam], palate=False, model=model)[0]
    files = list((tmp_path / "tongue_ti" / "equilibria").glob("*.npz"))
    assert len(files) == 1
    monkeypatch.setattr(sim_module, "_equilibrium_cache", {})
    again = sim_module.equilibria([lam], palate=False, model=model)[0]
    assert np.array_equal(again.nodes_mm, first.nodes_mm)
    assert again.residual_speed_mm_s == first.residual_speed_mm_s
    # another parameter, another entry
    other = model.with_params(E_passive_pa=13000.0)
    sim_module.equilibria([lam], palate=False, model=other)
    assert len(list((tmp_path / "tongue_ti" / "equilibria").glob("*.npz"))) == 2
    # switched off: nothing new is written
    monkeypatch.setenv("TONGUE_TI_EQUILIBRIUM_CACHE", "0")
    monkeypatch.setattr(sim_module, "_equilibrium_cache", {})
    sim_module.equilibria([lam * 0.99], palate=False, model=model)
    assert len(list((tmp_path / "tongue_ti" / "equilibria").glob("*.npz"))) == 2


def test_element_setup_round_trips_through_the_disk_cache(tmp_path, monkeypatch):
    from tongue_ti.kernels import problem

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(problem, "_MESH_CACHE", {})
    mesh = tongue_ti.TongueModel.default().mesh
    args = (mesh.nodes, mesh.quads, 0.49, 10.0)
    first = problem.prepare_mesh(*args)
    files = list((tmp_path / "tongue_ti" / "mesh").glob("*.npz"))
    assert len(files) == 1
    monkeypatch.setattr(problem, "_MESH_CACHE", {})
    again = problem.prepare_mesh(*args)  # read back from disk
    for name in ("khat", "grad0", "detj_gauss"):
        assert np.array_equal(getattr(again, name), getattr(first, name))
    problem.prepare_mesh(*args, integration="full")
    assert len(list((tmp_path / "tongue_ti" / "mesh").glob("*.npz"))) == 2
    monkeypatch.setenv("TONGUE_TI_MESH_CACHE", "0")
    monkeypatch.setattr(problem, "_MESH_CACHE", {})
    problem.prepare_mesh(mesh.nodes, mesh.quads, 0.45, 10.0)
    assert len(list((tmp_path / "tongue_ti" / "mesh").glob("*.npz"))) == 2
