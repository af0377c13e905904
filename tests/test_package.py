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
        with pytest.raises(ValueError, match=r"stiffening_exponent=.* must lie in \(0, 4\]"):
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
