"""Issue 27, items 6-12: inputs that used to lose silently, outputs left half-written, messages
that did not say what is wrong.  In-process (``cli.main``), with the simulation replaced where
only the command's handling is tested, so each test takes well under a second."""
import csv
import errno
import importlib
import os
import signal
import sys
import time
import types
import warnings

import numpy as np
import pytest

import tongue_ti
from tongue_ti import cli
from tongue_ti.engine import equilibrium_cache as cache
from tongue_ti.engine.config import Config, ConfigError
from tongue_ti.engine.sweep_axes import parse_sweep_axis
from tongue_ti.model.control import Timing
from tongue_ti import errors
from tongue_ti.errors import InputError
from tongue_ti.engine.export import OutputStage
from tongue_ti.engine.results import SimulationResult

sim_module = importlib.import_module("tongue_ti.engine.simulate")
sweep_module = sys.modules["tongue_ti.studies.sweep"]
cli_sweep = importlib.import_module("tongue_ti.cli.sweep")  # the sweep command's module


def files_under(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.fixture
def no_simulation(monkeypatch):
    """A simulation that must not start: the input or output is refused before the run."""
    def refuse(*args, **kwargs):
        raise AssertionError("the run started although its input or output is refused")

    monkeypatch.setattr(sim_module, "simulate_batch", refuse)


# -- item 6: an explicit value and its alias -------------------------------------------------
@pytest.mark.parametrize("timing", [{"hold": 100, "v1_hold_ms": 200},
                                    {"v1_hold_ms": 200, "hold": 100},
                                    {"trans": 10, "cv_transition_ms": 40}])
def test_alias_and_field_with_different_values_conflict(timing):
    with pytest.raises(InputError) as err:
        Timing.from_any(timing)
    a, b = timing
    assert repr(a) in str(err.value) and repr(b) in str(err.value)  # names both keys


def test_alias_and_field_that_agree_are_fine_and_the_base_does_not_conflict():
    assert Timing.from_any({"hold": 100, "v1_hold_ms": 100}).v2_hold_ms == 100
    # a study file's hold=100 under a command line's v1_hold_ms=200: the later one wins
    cfg = Config.from_dict({"timing": {"hold": 100}}).merged(timing={"v1_hold_ms": 200})
    assert (cfg.timing.v1_hold_ms, cfg.timing.v2_hold_ms) == (200, 100)
    with pytest.raises(ConfigError, match="hold"):
        Config.from_dict({"timing": {"hold": 100, "v2_hold_ms": 300}})


@pytest.mark.parametrize("argv, names", [
    (["--timing", "hold=100,v1_hold_ms=200"], ("hold", "v1_hold_ms")),
    (["--timing", "v1_hold_ms=200,hold=100"], ("hold", "v1_hold_ms")),
    (["--set", "dt_s=0.001", "--dt-ms", "0.5"], ("--dt-ms", "dt_s")),
])
def test_cli_conflicts_are_refused(argv, names, capsys, tmp_path, monkeypatch, no_simulation):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", "aka", *argv]) == 2
    err = capsys.readouterr().err
    assert all(n in err for n in names) and len(err.strip().splitlines()) == 1, err


def test_cli_dt_given_twice_with_one_value_is_fine(monkeypatch):
    args = cli.build_parser().parse_args(["simulate", "aka", "--set", "dt_s=0.001", "--dt-ms", "1"])
    assert cli.build_config(args).params["dt_s"] == pytest.approx(1e-3)


# -- item 7: every output checked before the run, committed together ------------------------
@pytest.mark.parametrize("setup, argv, says", [
    ("c/aka.csv", ["--out", "x.npz", "--csv", "c"], "is a directory"),
    (None, ["--out", "x.npz", "--csv", "x.npz"], "is also the file --out writes"),
    (None, ["--out", "x.npz", "--vtk", "x.npz"], "is also the file --out writes"),
    ("x.config.toml", ["--out", "x.npz"], "is a directory"),
    ("c/aka.partial.csv", ["--csv", "c", "--keep-partial"], "is a directory"),
])
def test_output_collisions_are_refused_before_the_run(setup, argv, says, tmp_path, monkeypatch,
                                                      capsys, no_simulation):
    monkeypatch.chdir(tmp_path)
    if "--vtk" in argv:
        pytest.importorskip("meshio")
    if setup:
        (tmp_path / setup).mkdir(parents=True)
    before = files_under(tmp_path)
    assert cli.main(["simulate", "aka", *argv]) == 2
    err = capsys.readouterr().err
    assert says in err and ".tmp" not in err, err
    assert files_under(tmp_path) == before  # nothing written, no temporary file


def test_sweep_output_collides_with_a_directory(tmp_path, monkeypatch, capsys, no_simulation):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sw.config.toml").mkdir()
    assert cli.main(["sweep", "aka", "--param", "k_back.GGp=0,1", "--out", "sw.csv"]) == 2
    assert "sw.config.toml" in capsys.readouterr().err


def test_commit_is_all_or_nothing(tmp_path):
    (tmp_path / "a.txt").write_text("the earlier a")
    stage = OutputStage()
    stage.path(tmp_path / "a.txt").write_text("new a")
    stage.path(tmp_path / "b.txt").write_text("new b")
    (tmp_path / "b.txt").mkdir()  # appears between the check and the commit
    with pytest.raises(OSError) as err:
        stage.commit()
    assert err.value.filename == str(tmp_path / "b.txt")  # the output, not a temporary name
    assert (tmp_path / "a.txt").read_text() == "the earlier a"  # restored
    assert files_under(tmp_path) == ["a.txt", "b.txt"]  # no temporary or backup file


def test_commit_replaces_and_keeps_no_backup(tmp_path):
    (tmp_path / "a.txt").write_text("old")
    with OutputStage() as stage:
        stage.path(tmp_path / "a.txt").write_text("new")
        stage.path(tmp_path / "b.txt").write_text("b")
    assert (tmp_path / "a.txt").read_text() == "new"
    assert files_under(tmp_path) == ["a.txt", "b.txt"]


# -- item 8 and 9 in-process: a sweep whose disk fills up, or that gets SIGTERM --------------
def fake_rows(chunk):
    return [{"run": n, **values, "status": "ok", "sequence": kw["sequence"],
             "palate": kw["palate"], "dt_s": 5e-4, "ok": True, "closure_onset_ms": 100.0 + n,
             "warning": "", "error": ""} for n, values, kw in chunk]


def test_a_full_disk_at_the_end_of_a_sweep_keeps_the_rows(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sweep_module, "run_chunk", fake_rows)
    real = cli_sweep.write_sweep

    def full(out, *args):
        if out.name == "sw.csv":  # the final table: the disk is full by now
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(out))
        return real(out, *args)

    monkeypatch.setattr(cli_sweep, "write_sweep", full)  # where cmd_sweep looks it up
    rc = cli.main(["sweep", "aka", "--param", "k_back.GGp=0:3:4", "--batch-size", "1",
                   "--out", "sw.csv", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "No space left on device" in err and "'sw.csv'" in err, err
    assert "4 finished rows are in sw.partial.csv" in err
    with open(tmp_path / "sw.partial.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["closure_onset_ms"]) for r in rows] == [100.0, 101.0, 102.0, 103.0]
    assert files_under(tmp_path) == ["sw.partial.config.toml", "sw.partial.csv"]


def test_a_finished_sweep_leaves_no_partial(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sweep_module, "run_chunk", fake_rows)
    assert cli.main(["sweep", "aka", "--param", "k_back.GGp=0:1:2", "--batch-size", "1",
                     "--out", "sw.csv", "--quiet"]) == 0
    assert files_under(tmp_path) == ["sw.config.toml", "sw.csv"]


@pytest.mark.parametrize("signum, code, word", [(signal.SIGTERM, 143, "terminated (SIGTERM)"),
                                                (signal.SIGINT, 130, "interrupted")])
def test_a_signal_during_a_sweep_keeps_the_finished_rows(signum, code, word, tmp_path,
                                                         monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    calls = []

    def rows_then_signal(chunk):
        calls.append(1)
        if len(calls) == 2:
            os.kill(os.getpid(), signum)
            time.sleep(1)  # the handler raises in here
        return fake_rows(chunk)

    monkeypatch.setattr(sweep_module, "run_chunk", rows_then_signal)
    # a test run started in the background inherits SIGINT ignored, which main() keeps: give
    # this process Python's own handler, as a terminal's child has it
    saved_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        before = signal.getsignal(signal.SIGTERM)
        rc = cli.main(["sweep", "aka", "--param", "k_back.GGp=0:2:3", "--batch-size", "1",
                       "--out", "sw.csv", "--quiet"])
    finally:
        signal.signal(signal.SIGINT, saved_int)
    err = capsys.readouterr().err
    assert rc == code and f"{word} after 1 of 3 runs" in err, err
    assert signal.getsignal(signal.SIGTERM) == before  # main() restores the handlers
    with open(tmp_path / "sw.partial.csv", newline="") as fh:
        assert [r["status"] for r in csv.DictReader(fh)] == ["ok", "not run", "not run"]


def records(stats, n=13):
    """A SimulationResult of ``n`` records of the rest posture (no run needed) and ``stats``."""
    model = tongue_ti.TongueModel.default()
    nodes = np.repeat(np.asarray(model.mesh.nodes, float)[None], n, axis=0)
    zeros = np.zeros((n, model.mesh.n_nodes))
    return SimulationResult(
        time_s=np.arange(n) * 1e-3, nodes_mm=nodes, muscle_force_n=np.zeros((n, 7)),
        contact_force_n=zeros, penetration_mm=zeros,
        youngs_modulus_pa=np.full((n, model.mesh.n_elements), 1.5e4),
        lambda_mm=np.repeat(model.muscles.rest_lambda_mm()[None], n, axis=0),
        tracked_nodes=tuple(model.tracked_nodes), dt_s=1e-3, sequence="aka", stats=stats)


def test_an_ignored_signal_stays_ignored(tmp_path, monkeypatch):
    """nohup or a shell's background job starts the command with SIGINT ignored: so it stays."""
    monkeypatch.chdir(tmp_path)

    def rows_and_signal(chunk):
        os.kill(os.getpid(), signal.SIGINT)
        return fake_rows(chunk)

    monkeypatch.setattr(sweep_module, "run_chunk", rows_and_signal)
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        rc = cli.main(["sweep", "aka", "--param", "k_back.GGp=0:1:2", "--batch-size", "1",
                       "--out", "sw.csv", "--quiet"])
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)
    assert rc == 0 and len(read_rows(tmp_path / "sw.csv")) == 2


def read_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_an_interrupted_partial_says_so():
    part = records({"partial": True, "failed_at_s": 0.012,
                    "failure": "interrupted (Ctrl-C) at t = 12 ms"})
    assert part.quality_warnings()[0] == "partial: interrupted (Ctrl-C) at t = 12 ms"
    failed = records({"partial": True, "failed_at_s": 0.012, "failure": "element 3 inverted"})
    assert failed.quality_warnings()[0] == "partial: the run failed at t = 12.00 ms"


# -- item 10: the equilibrium cache ----------------------------------------------------------
def fake_equilibrium(model):
    n = model.mesh.n_nodes
    return types.SimpleNamespace(
        lambda_mm=model.muscles.rest_lambda_mm() * 0.9, nodes_mm=np.asarray(model.mesh.nodes),
        muscle_force_n=np.ones(7), youngs_modulus_pa=np.ones(model.mesh.n_elements),
        penetration_mm=np.zeros(n), settle_time_s=0.1, residual_speed_mm_s=0.01, palate=True)


@pytest.mark.parametrize("damage", ["truncate", "empty", "shape"])
def test_a_damaged_cache_entry_is_dropped_with_one_warning(damage, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    model = tongue_ti.TongueModel.default()
    eq, settle = fake_equilibrium(model), (5e-4, 1.0)
    if damage == "shape":
        eq.nodes_mm = eq.nodes_mm[:10]
    cache.save(eq, model, True, settle)
    (entry,) = (tmp_path / "tongue_ti" / "equilibria").glob("*.npz")
    if damage != "shape":  # a sound entry loads
        assert cache.load(eq.lambda_mm, model, True, settle) is not None
    if damage == "truncate":
        entry.write_bytes(entry.read_bytes()[:200])
    elif damage == "empty":
        entry.write_bytes(b"")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert cache.load(eq.lambda_mm, model, True, settle) is None
    assert len(caught) == 1 and caught[0].category is errors.CacheWarning
    assert str(entry) in str(caught[0].message)
    assert not entry.exists()  # dropped: the next settle writes it again


def test_a_full_cache_disk_leaves_no_temporary_file(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    model = tongue_ti.TongueModel.default()

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(cache.np, "savez", full)
    cache.save(fake_equilibrium(model), model, True, (5e-4, 1.0))
    assert list((tmp_path / "tongue_ti" / "equilibria").iterdir()) == []


# -- item 11: the run count before the product ------------------------------------------------
def test_a_huge_axis_is_refused_at_once():
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match="COUNT 1000000000 .* more than the 5000 runs"):
        parse_sweep_axis("k_back.GGp=-1:1:1000000000")
    with pytest.raises(ConfigError, match="more than the 5000 runs"):
        parse_sweep_axis("E_max_pa=" + ",".join(["1e5"] * 5001))
    with pytest.raises(ConfigError, match="the sweep has 1000000000 runs, more than 5000"):
        tongue_ti.sweep("aka", {"k_back.GGp": range(10 ** 9)})
    assert time.perf_counter() - t0 < 1.0


# -- item 12: messages that say what is wrong ------------------------------------------------
def test_speaker_directory_message(tmp_path, capsys, no_simulation):
    (tmp_path / "av_model.xml").write_text("<x/>")
    assert cli.main(["simulate", "aka", "--speaker", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is a directory" in err and "av_model.xml" in err and "not found" not in err


@pytest.mark.parametrize("doc, says", [
    ('{"targets": 3}', ["'targets' is a number", "'rest_lambda_mm' is missing"]),
    ('[1, 2]', ["holds an array"]),
    ('{"targets": {}, "rest_lambda_mm": "x"}', ["'rest_lambda_mm' is a string"]),
])
def test_targets_file_message(doc, says, tmp_path, capsys, no_simulation):
    (tmp_path / "t.json").write_text(doc)
    assert cli.main(["simulate", "aka", "--targets", str(tmp_path / "t.json")]) == 2
    err = capsys.readouterr().err
    assert all(s in err for s in says) and "lacks them" not in err, err


def test_sweep_params_as_a_string_message():
    with pytest.raises(ConfigError, match=r"params='k_back.GGp=-1:1:3' is a string; give a list"):
        tongue_ti.sweep("aka", "k_back.GGp=-1:1:3")
