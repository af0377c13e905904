"""The `tongue-ti` command, driven as a subprocess (`python -m tongue_ti.cli`).

Success paths run real (1 ms step) simulations; every bad input must fail before any simulation
with one line on stderr, exit code 2 and no file left behind.
"""
import csv
import os
import subprocess
import sys

import numpy as np
import pytest

from tongue_ti import SimulationResult
from tongue_ti import config as cfgmod
from tongue_ti.config import tomllib  # tomli on Python 3.10
from tongue_ti.export import read_csv, read_ema_csv


def run_cli(*args, cwd, timeout=240):
    env = dict(os.environ, MPLBACKEND="Agg", ENABLE_TAICHI_HEADER_PRINT="0",
               TI_SKIP_VERSION_CHECK="on")
    env.pop("TONGUE_TI_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "tongue_ti.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, env=env, timeout=timeout)


def files_under(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


def test_simulate_writes_every_output(tmp_path):
    r = run_cli("simulate", "aka", "--dt-ms", "1", "--out", "r.npz", "--csv", "out",
                "--plot", "p.png", "--vtk", "vtk", "--vtk-every", "100", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # not a terminal: no progress bar
    out = r.stdout
    for text in ("[aka]  palate on  dt 1 ms", "closure ", "node 1 (mesh node", "node 4 (mesh node",
                 "clockwise", "peak muscle force  GGp", "max penetration", "wrote r.npz"):
        assert text in out, text
    assert files_under(tmp_path) == sorted([
        "r.npz", "r.config.toml", "p.png", "p.config.toml", "out/aka.csv", "out/aka_ema.csv",
        "out/aka.config.toml", "vtk/aka.pvd", "vtk/aka.config.toml",
        *[f"vtk/aka_{k:04d}.vtu" for k in range(6)]])  # records 0, 100, …, 400 and 460

    result = SimulationResult.load(tmp_path / "r.npz")
    assert result.sequence == "aka" and result.dt_s == 1e-3 and result.nodes_mm.shape[1:] == (221, 2)
    # the effective configuration beside the result reads back to the run's settings
    saved = cfgmod.read_config(tmp_path / "r.config.toml")
    expected = cfgmod.config_from_result(result.config)
    assert saved.params == expected.params and saved.targets == expected.targets
    assert saved.timing == expected.timing and saved.sequence == "aka"
    cols = read_csv(tmp_path / "out" / "aka.csv")
    assert np.array_equal(cols["node3_x_mm"], result.tracked_path_mm()[:, 2, 0])
    assert np.array_equal(cols["GGp_force_n"], result.muscle_force_n[:, 0])
    ema = read_ema_csv(tmp_path / "out" / "aka_ema.csv")
    assert ema.sensors == ("T1", "T2", "T3", "T4") and ema.sample_rate_hz == 1000
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_sweep_writes_one_row_per_run(tmp_path):
    # shorter holds (60 ms instead of 150/100) keep the two runs quick
    r = run_cli("sweep", "aka", "--dt-ms", "1", "--timing", "hold=60,k_hold=60",
                "--param", "k_back.GGp=0:1:2", "--out", "sw.csv", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and r.stderr == ""
    assert files_under(tmp_path) == ["sw.config.toml", "sw.csv"]
    with open(tmp_path / "sw.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(row["k_back.GGp_shift_mm"]) for row in rows] == [0.0, 1.0]
    for row in rows:
        assert row["status"] == "ok", row["error"]
        for col in ("closure_onset_ms", "closure_release_ms", "node3_forward_slide_mm",
                    "node1_loop", "GGp_peak_force_n", "max_penetration_mm"):
            assert row[col] != ""
    doc = tomllib.loads((tmp_path / "sw.config.toml").read_text())
    assert doc["sweep"]["params"] == ["k_back.GGp=0:1:2"] and doc["solver"]["dt_s"] == 1e-3
    assert doc["timing"]["v1_hold_ms"] == 60 and doc["timing"]["k_hold_ms"] == 60


def test_sweep_keeps_the_row_of_a_failed_run(tmp_path):
    # a 1 nm penetration limit stops the first point at first contact; the second finishes
    r = run_cli("sweep", "aka", "--dt-ms", "1", "--timing", "hold=60,k_hold=60",
                "--param", "max_penetration_mm=1e-6:2:2", "--out", "sw.csv", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "sw.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [row["status"] for row in rows] == ["failed", "ok"]
    assert "palate penetration ran away" in rows[0]["error"] and rows[0]["closure_onset_ms"] == ""
    assert rows[1]["error"] == "" and float(rows[1]["closure_onset_ms"]) > 0


def test_diverging_run_fails_cleanly(tmp_path):
    # a 1 nm penetration limit stops the run at first contact (about 200 ms into [aka])
    r = run_cli("simulate", "aka", "--dt-ms", "1", "--set", "max_penetration_mm=1e-6",
                "--out", "r.npz", "--csv", "out", cwd=tmp_path)
    assert r.returncode == 2
    assert "palate penetration ran away" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert files_under(tmp_path) == [] and not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["simulate", "sweep", "report", "targets"])
def test_help(command, tmp_path):
    r = run_cli(command, "--help", cwd=tmp_path)
    assert r.returncode == 0 and "usage: tongue-ti " + command in r.stdout


def test_targets_table_and_report_list(tmp_path):
    r = run_cli("targets", "--no-equilibrium", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for name in ("rest", "a ", "i ", "u ", "k_front", "k_back"):
        assert name in r.stdout
    r = run_cli("report", "--list", cwd=tmp_path)
    assert r.returncode == 0 and "fig06_aka" in r.stdout


INPUTS = {
    "unknown.toml": "sequence = 'aka'\n[model]\nE_maxx_pa = 3\n",
    "broken.toml": "[timing\n",
    "nan.toml": "[model]\nE_max_pa = nan\n",
    "muscle.toml": "GGp = 30\nFOO = 2\n",
    "range.toml": "GGp = 5\n",
}

BAD = [
    (["simulate", "akx"], "unknown phoneme 'x'"),
    (["simulate", "aa"], "expected V1-k-V2"),
    (["simulate", "aka", "--dt-ms", "5"], "--dt-ms 5 is outside the range"),
    (["simulate", "aka", "--dt-ms", "nan"], "'nan' is not finite"),
    (["simulate", "aka", "--timing", "hold150"], "expected KEY=VALUE pairs"),
    (["simulate", "aka", "--timing", "hodl=3"], "unknown key 'hodl'; valid: hold, trans"),
    (["simulate", "aka", "--timing", "hold=-5"], "finite duration >= 0 ms"),
    (["simulate", "aka", "--timing", "hold=1e9"], "at most 60000 ms"),
    (["simulate", "aka", "--set", "newton_iterations=0"], "newton_iterations=0 is out of range"),
    (["simulate", "aka", "--config", "missing.toml"], "'missing.toml' not found"),
    (["simulate", "--config", "unknown.toml"], "unknown key 'E_maxx_pa' in [model]"),
    (["simulate", "aka", "--config", "broken.toml"], "not valid TOML"),
    (["simulate", "aka", "--config", "nan.toml"], "E_max_pa = nan is not finite"),
    (["simulate", "aka", "--target", "k_back=none.toml"], "target file 'none.toml' not found"),
    (["simulate", "aka", "--target", "k_back=muscle.toml"], "unknown muscle 'FOO'"),
    (["simulate", "aka", "--target", "k_back=range.toml"], "outside the allowed range"),
    (["simulate", "aka", "--target", "k_mid=range.toml"], "unknown target 'k_mid'"),
    (["simulate", "aka", "--set", "E_max_pa=inf"], "E_max_pa = inf is not finite"),
    (["simulate", "aka", "--set", "youngs=1"], "unknown model parameter 'youngs'"),
    (["simulate", "aka", "--out", "r.txt"], "must end in .npz"),
    (["simulate", "aka", "--plot", "nodir/p.png"], "directory 'nodir' does not exist"),
    (["simulate"], "no sequence given"),
    (["sweep", "aka", "--param", "k_back.GGp=4:-4:x"], "COUNT 'x'"),
    (["sweep", "aka", "--param", "k_back.GGp=-4:4"], "must be START:STOP:COUNT"),
    (["sweep", "aka", "--param", "k_back.GXp=1:2:2"], "unknown muscle 'GXp'"),
    (["sweep", "aka", "--param", "bogus=1:2:2"], "sweep parameter 'bogus' is unknown"),
    (["sweep", "aka", "--param", "k_back.GGp=-40:0:2"], "sweep point k_back.GGp_shift_mm=-40"),
    (["sweep", "oka", "--param", "E_max_pa=1e5"], "unknown phoneme 'o'"),
    (["sweep", "aka", "--out", "s.csv"], "no sweep parameter"),
    (["report", "--only", "fig99"], "no report matches 'fig99'"),
]


@pytest.mark.parametrize("argv, message", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_exits_2_with_one_line(argv, message, tmp_path):
    for name, text in INPUTS.items():
        (tmp_path / name).write_text(text)
    extra = ["--out", "r.npz", "--csv", "out"] if argv[0] == "simulate" and "--out" not in argv else []
    r = run_cli(*argv, *extra, cwd=tmp_path, timeout=60)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"tongue-ti {argv[0]}: error: ") and message in lines[0], lines[0]
    assert r.stdout == ""
    assert files_under(tmp_path) == sorted(INPUTS)  # nothing written, not even a temporary
