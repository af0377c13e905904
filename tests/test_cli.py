"""The `tongue-ti` command: one end-to-end run as a subprocess (`python -m tongue_ti.cli`), the
rest through `tongue_ti.cli.main` in this process (conftest's ``run_main``: the same exit code,
stdout and stderr, without a process's start-up and kernel build each).

Success paths run real (1 ms step) simulations; every bad input must fail before any simulation
with one line on stderr, exit code 2 and no file left behind.
"""
import csv
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from tongue_ti import SimulationResult
from tongue_ti.engine import config as cfgmod
from tongue_ti.engine.config import tomllib  # tomli on Python 3.10
from tongue_ti.engine.export import read_csv, read_ema_csv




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


def test_sweep_writes_one_row_per_run(tmp_path, run_main):
    # shorter holds (60 ms instead of 150/100) keep the two runs quick
    r = run_main("sweep", "aka", "--dt-ms", "1", "--timing", "hold=60,k_hold=60",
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
    assert doc["sweep"]["out"] == "sw.csv"
    for row in rows:  # quality columns: a finished, unfolded, converged run (a split step at
        # the impact on the palate is not a warning)
        assert (row["ok"], row["folded"], row["unconverged_steps"]) == ("True", "False", "0")
        assert int(row["split_steps"]) >= 0 and 0 < float(row["worst_jacobian_ratio"]) < 1
    first = (tmp_path / "sw.csv").read_text()

    # a rerun from the sweep's own configuration writes to the same file name
    (tmp_path / "sw.csv").unlink()
    r = run_main("sweep", "--config", "sw.config.toml", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert files_under(tmp_path) == ["sw.config.toml", "sw.csv"]
    assert (tmp_path / "sw.csv").read_text() == first


def test_sweep_keeps_the_row_of_a_failed_run(tmp_path, run_main):
    # a 1 nm penetration limit stops a run at first contact; one Newton iteration (the linearly
    # implicit step, which accepts its steps) leaves steps unconverged: one row failed, one
    # with a warning, one ok per newton_iterations value
    r = run_main("sweep", "aka", "--dt-ms", "1", "--timing", "hold=60,k_hold=60",
                 "--param", "newton_iterations=1,10", "--param", "max_penetration_mm=1e-6:2:2",
                 "--out", "sw.csv", "--quiet", "--fail-on-warning", cwd=tmp_path)
    assert r.returncode == 3, r.stderr  # --fail-on-warning; the CSV is written all the same
    assert files_under(tmp_path) == ["sw.config.toml", "sw.csv"]
    with open(tmp_path / "sw.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [row["status"] for row in rows] == ["failed", "warning", "failed", "ok"]
    for row in rows[::2]:  # failed rows keep the run's identity and what it measured before
        assert "palate penetration ran away" in row["error"] and row["closure_onset_ms"] == ""
        assert (row["sequence"], row["palate"], row["dt_s"], row["ok"]) == ("aka", "True", "0.001",
                                                                          "False")
        assert float(row["failed_at_ms"]) > 0 and row["worst_jacobian_ratio"] != ""
    assert rows[1]["ok"] == "False" and int(rows[1]["unconverged_steps"]) > 0
    assert rows[1]["warning"].startswith("Newton did not converge in ")
    assert rows[3]["error"] == rows[3]["warning"] == "" and float(rows[3]["closure_onset_ms"]) > 0
    # the swept value keeps its column; the measure of the same name gets _measured
    assert [float(row["max_penetration_mm"]) for row in rows] == [1e-6, 2.0, 1e-6, 2.0]
    assert float(rows[3]["max_penetration_mm_measured"]) < 0.1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 4 and "Traceback" not in r.stderr and "RuntimeWarning" not in r.stderr
    assert lines[0].startswith("tongue-ti sweep: warning: run 0 [aka] (newton_iterations=1, "
                               "max_penetration_mm=1e-06) failed: palate penetration ran away")
    assert lines[1].startswith("tongue-ti sweep: warning: run 1 [aka] (newton_iterations=1, "
                               "max_penetration_mm=2): Newton did not converge in ")
    assert lines[3].startswith("tongue-ti sweep: error: 3 of 4 runs failed or gave warnings")


def test_sweep_keeps_the_finished_rows_on_ctrl_c(tmp_path, run_main, monkeypatch):
    # Ctrl-C while the second batch runs (a KeyboardInterrupt out of its simulate_batch)
    import importlib

    S = importlib.import_module("tongue_ti.engine.simulate")  # the module, not simulate()
    real, calls = S.simulate_batch, []

    def interrupted(specs, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(specs, **kw)

    monkeypatch.setattr(S, "simulate_batch", interrupted)
    (tmp_path / "sw.csv").write_text("an earlier sweep\n")
    r = run_main("sweep", "aka", "--dt-ms", "1", "--timing", "hold=60,k_hold=60", "--param",
                 "k_back.GGp=0:2:3", "--batch-size", "1", "--out", "sw.csv", "--quiet",
                 cwd=tmp_path)
    assert len(calls) == 2
    assert r.returncode == 130, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "interrupted after 1 of 3 runs" in r.stderr and "sw.partial.csv" in r.stderr
    assert (tmp_path / "sw.csv").read_text() == "an earlier sweep\n"  # untouched
    assert files_under(tmp_path) == ["sw.csv", "sw.partial.config.toml", "sw.partial.csv"]
    with open(tmp_path / "sw.partial.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [row["status"] for row in rows] == ["ok", "not run", "not run"]
    assert [float(row["k_back.GGp_shift_mm"]) for row in rows] == [0.0, 1.0, 2.0]
    assert float(rows[0]["closure_onset_ms"]) > 0 and rows[1]["closure_onset_ms"] == ""


def test_diverging_run_fails_cleanly(tmp_path, run_main):
    # a 1 nm penetration limit stops the run at first contact (about 200 ms into [aka]): exit
    # code 3 (not 2, a typo's), one line naming the run by its parameters, time, node and cause
    r = run_main("simulate", "aka", "--dt-ms", "1", "--set", "max_penetration_mm=1e-6",
                 "--out", "r.npz", "--csv", "out", cwd=tmp_path)
    assert r.returncode == 3, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    line = r.stderr.strip()
    assert line.startswith("tongue-ti simulate: error: [aka] (max_penetration_mm=1e-06, dt 1 ms) "
                           "failed: palate penetration ran away at t = "), line
    assert re.search(r"at t = \d+\.\d\d ms: .* at node \d+ \(column 9, row 12\)", line), line
    assert "simulation 0" not in line and "nothing written (--keep-partial" in line
    assert files_under(tmp_path) == [] and not (tmp_path / "out").exists()


def test_keep_partial_writes_the_records_up_to_the_failure(tmp_path, run_main):
    r = run_main("simulate", "aka", "--dt-ms", "1", "--set", "max_penetration_mm=1e-6",
                 "--out", "r.npz", "--csv", "out", "--keep-partial", cwd=tmp_path)
    assert r.returncode == 3, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "kept the " in r.stderr
    assert files_under(tmp_path) == sorted([
        "r.partial.npz", "r.partial.config.toml", "out/aka.partial.csv",
        "out/aka_ema.partial.csv", "out/aka.partial.config.toml"])
    part = SimulationResult.load(tmp_path / "r.partial.npz")
    assert part.partial and not part.ok and part.quality()["failed_at_ms"] == part.failed_at_ms
    t_fail = float(re.search(r"at t = (\d+\.\d+) ms", r.stderr).group(1))
    assert part.failed_at_ms == pytest.approx(t_fail, abs=0.01)
    assert 1e3 * part.time_s[-1] == pytest.approx(t_fail)  # the last record: the failing state
    assert np.isfinite(part.nodes_mm).all() and (np.abs(part.nodes_mm[-1]) > 1).all()
    meta = json.loads(str(np.load(tmp_path / "r.partial.npz")["meta"]))
    assert meta["partial"] is True and meta["failed_at_ms"] == part.failed_at_ms
    text = (tmp_path / "out" / "aka.partial.csv").read_text()
    assert text.startswith("# partial: the run failed at t = ")
    assert len(read_csv(tmp_path / "out" / "aka.partial.csv")["time_s"]) == len(part.time_s)
    assert "partial" in read_ema_csv(tmp_path / "out" / "aka_ema.partial.csv").meta
    assert "# Partial result: the run failed" in (tmp_path / "r.partial.config.toml").read_text()


def test_unconverged_run_warns_in_one_line_naming_it(tmp_path, run_main):
    # one Newton iteration (the linearly implicit step, which accepts its steps) cannot reach a
    # 1e-9 mm tolerance: the run finishes, unconverged
    r = run_main("simulate", "aka", "--dt-ms", "1", "--timing", "hold=60,k_hold=60",
                 "--set", "newton_iterations=1", "--set", "newton_tol_mm=1e-9",
                 "--set", "chord_check=false", "--out", "r.npz", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "RuntimeWarning" not in r.stderr and "Traceback" not in r.stderr
    assert lines[0].startswith("tongue-ti simulate: warning: [aka] (v1_hold=60 ms, k_hold=60 ms, "
                               "v2_hold=60 ms, newton_iterations=1, newton_tol_mm=1e-09, "
                               "chord_check=False, dt 1 ms): Newton did not converge in "), lines[0]
    res = SimulationResult.load(tmp_path / "r.npz")
    assert not res.ok and res.unconverged_steps > 0 and not res.folded
    assert res.split_steps == 0 and res.worst_jacobian_ratio > 0


@pytest.mark.parametrize("command", ["simulate", "sweep", "report", "targets"])
def test_help(command, tmp_path, run_main):
    r = run_main(command, "--help", cwd=tmp_path)
    assert r.returncode == 0 and "usage: tongue-ti " + command in r.stdout


def test_targets_table_and_report_list(tmp_path, run_main):
    r = run_main("targets", "--no-equilibrium", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for name in ("rest", "a ", "i ", "u ", "k_front", "k_back"):
        assert name in r.stdout
    r = run_main("report", "--list", cwd=tmp_path)
    assert r.returncode == 0 and "fig06_aka" in r.stdout


INPUTS = {
    "unknown.toml": "sequence = 'aka'\n[model]\nE_maxx_pa = 3\n",
    "broken.toml": "[timing\n",
    "nan.toml": "[model]\nE_max_pa = nan\n",
    "muscle.toml": "GGp = 30\nFOO = 2\n",
    "range.toml": "GGp = 5\n",
    "k.toml": "GGp = 30\n",
    "latin1.toml": "# Zunge für GGp\nGGp = 30\n".encode("latin-1"),
    "string.toml": "[targets.k_back]\nGGp = \"30\"\n",
    "sweep_out.toml": "sequence = 'aka'\n[sweep]\nparams = ['k_back.GGp=0:1:2']\nout = 'x.txt'\n",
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
    # issue 20: options that were ignored, silently replaced or ended in a traceback
    (["simulate", "aka", "--ema-rate", "250", "--out", "r.npz"],
     "--ema-rate 250 resamples the EMA file of --csv DIR; give --csv DIR too"),
    (["simulate", "aka", "--ema-rate", "1e7"], "--ema-rate 1e+07 Hz would write about 750 MiB of EMA samples"),
    (["simulate", "aka", "--ema-rate", "0"], "give a sample rate > 0 Hz"),
    (["simulate", "aka", "--target", "k_back=k.toml", "--target", "k_back=range.toml"],
     "--target k_back= is given twice ('k.toml' and 'range.toml')"),
    (["simulate", "aka", "--set", "E_max_pa=1e5", "--set", "E_max_pa=2e5"],
     "--set E_max_pa= is given twice"),
    (["simulate", "aka", "--timing", "hold=100,hold=120"], "hold is given twice"),
    (["simulate", "aka", "--config", "latin1.toml"],
     "configuration file 'latin1.toml' is not UTF-8 text (byte 0xfc at position 9)"),
    (["simulate", "aka", "--target", "k_back=latin1.toml"], "target file 'latin1.toml' is not UTF-8"),
    (["simulate", "aka", "--config", "."], "configuration file '.' is a directory"),
    (["simulate", "aka", "--config", "string.toml"], "[targets.k_back] GGp = '30' must be a number"),
    (["simulate", "aka", "--vtk-every", "0"], "0 must be >= 1"),
    (["simulate", "aka", "--k-target", "k_mid"], "invalid choice: 'k_mid'"),
    (["simulate", "aka", "--animate", "a.mp4"], "must end in .gif or .html or .htm"),
    (["simulate", "aka", "--csv", "k.toml", "--out", "r.npz"], "exists and is not a directory"),
    (["simulate", "aka", "--dt-ms", "abc"], "'abc' is not a number"),
    (["simulate", "aka", "--set", "newton_iterations=2.5"], "must be a whole number"),
    (["simulate", "aka", "--set", "chord_check=maybe"], "must be true or false"),
    (["sweep", "aka", "--param", "k_back.GGp=0:1:2", "--batch-size", "0"], "0 must be >= 1"),
    (["sweep", "aka", "--param", "k_back.GGp=0:1:2", "--param", "k_back.GGp=1:2:2"],
     "sweep parameters repeat a name"),
    (["sweep", "--config", "sweep_out.toml"], "[sweep] out = 'x.txt' of sweep_out.toml must be"),
    (["sweep", "aka", "--param", "k_back.GGp=0:1:2", "--out", "x.txt"], "must end in .csv"),
    (["report", "--out", "k.toml"], "--out 'k.toml' exists and is not a directory"),
    (["report", "--out", "k.toml/rep"], "'k.toml' is a file, not a directory"),
]


@pytest.mark.parametrize("argv, message", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_exits_2_with_one_line(argv, message, tmp_path, run_main):
    for name, text in INPUTS.items():
        (tmp_path / name).write_bytes(text if isinstance(text, bytes) else text.encode())
    extra = ["--out", "r.npz", "--csv", "out"] if argv[0] == "simulate" and "--out" not in argv else []
    r = run_main(*argv, *extra, cwd=tmp_path, timeout=60)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"tongue-ti {argv[0]}: error: ") and message in lines[0], lines[0]
    assert r.stdout == ""
    assert files_under(tmp_path) == sorted(INPUTS)  # nothing written, not even a temporary


def test_a_full_disk_gives_one_line_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    import errno

    from tongue_ti import cli

    def full_disk(self, path):
        with open(path, "wb") as fh:
            fh.write(b"PK half a file")
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(SimulationResult, "save", full_disk)
    code = cli.main(["simulate", "aka", "--dt-ms", "1", "--timing", "hold=60,k_hold=60",
                     "--out", "r.npz", "--csv", "out", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith("tongue-ti simulate: error: cannot write '") and err.endswith(
        "No space left on device"), err
    assert files_under(tmp_path) == [] and not (tmp_path / "out").exists()


def test_report_into_a_folder_it_cannot_write_gives_one_line(tmp_path, monkeypatch, capsys):
    from pathlib import Path

    from tongue_ti import cli

    out = tmp_path / "ro"
    out.mkdir()
    real_mkdir = Path.mkdir

    def read_only(self, *a, **k):  # what a read-only folder does (the tests may run as root)
        if out in self.parents:
            raise PermissionError(13, "Permission denied", str(self))
        return real_mkdir(self, *a, **k)

    monkeypatch.setattr(Path, "mkdir", read_only)
    code = cli.main(["report", "--quick", "--only", "fig01", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err == f"tongue-ti report: error: cannot write '{out}/_executed': Permission denied"
    assert list(out.iterdir()) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
@pytest.mark.parametrize("argv, message", [
    (["simulate", "aka", "--out", "ro/r.npz"], "directory 'ro' is not writable"),
    (["report", "--out", "ro"], "--out 'ro': 'ro' is not writable"),
])
def test_read_only_folders_are_refused_before_anything_runs(argv, message, tmp_path, run_main):
    (tmp_path / "ro").mkdir()
    (tmp_path / "ro").chmod(0o555)
    try:
        r = run_main(*argv, cwd=tmp_path, timeout=60)
    finally:
        (tmp_path / "ro").chmod(0o755)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert files_under(tmp_path) == []


def test_interrupted_simulate_keeps_a_partial_result_with_keep_partial(tmp_path, monkeypatch):
    # in-process, with Ctrl-C injected at the second kernel launch (test_control_results.py)
    from test_control_results import _interrupt_second_chunk

    from tongue_ti import cli

    _interrupt_second_chunk(monkeypatch)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", "aka", "--timing", "hold=400", "--out", "r.npz", "--quiet",
                     "--keep-partial"]) == 130
    assert files_under(tmp_path) == ["r.partial.config.toml", "r.partial.npz"]
    res = SimulationResult.load(tmp_path / "r.partial.npz")
    assert res.partial and len(res.time_s) == 501
    assert "Partial result: interrupted (Ctrl-C)" in (tmp_path / "r.partial.config.toml").read_text()
    # without --keep-partial nothing is written
    _interrupt_second_chunk(monkeypatch)
    assert cli.main(["simulate", "aka", "--timing", "hold=400", "--out", "s.npz", "--quiet"]) == 130
    assert not (tmp_path / "s.npz").exists() and not (tmp_path / "s.partial.npz").exists()


def test_progress_bar_is_drawn_only_when_enabled(capsys):
    # tqdm on the given stream when enabled (a terminal, no --quiet); nothing at all otherwise
    import io

    from tongue_ti.cli import Progress

    err = io.StringIO()
    bar = Progress(3, "sweep [aka]", True, stream=err, unit="run")
    bar.update(0)
    bar.update(1, "fig01")
    bar.write("a line above the bar")
    bar.update(3)
    bar.clear()
    bar.clear()  # a second clear is harmless
    drawn = err.getvalue()
    assert "sweep [aka]" in drawn and "1/3" in drawn and "3/3" in drawn and "fig01" in drawn
    assert drawn.endswith("\r")  # cleared: the line is left blank for what follows
    status = Progress(None, "settling the targets", True, stream=err)
    status.update(0)
    status.clear()
    assert "settling the targets …" in err.getvalue()

    quiet = io.StringIO()
    bar = Progress(3, "sweep [aka]", False, stream=quiet)
    bar.update(1)
    bar.write("still printed")
    bar.clear()
    assert quiet.getvalue() == ""
    assert capsys.readouterr().out == "a line above the bar\nstill printed\n"
