"""Settled postures are cached on disk, keyed by everything they depend on."""
import importlib

import numpy as np

import tongue_ti

sim_module = importlib.import_module("tongue_ti.engine.simulate")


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
