"""tongue_ti.studies.sweep: the runs of a sweep, in this process and on a Dask LocalCluster of two worker
processes (the same table, bit for bit, even when a worker dies mid-sweep), and
`tongue-ti sweep --scheduler`."""
import importlib.util
import os
import sys
import threading

import pytest

import tongue_ti
from tongue_ti.engine.config import Config, ConfigError
from tongue_ti.studies.sweep import chunks, expand, table_columns, write_csv

HAS_DASK = importlib.util.find_spec("distributed") is not None
needs_dask = pytest.mark.skipif(not HAS_DASK, reason="dask.distributed is not installed "
                                "(pip install 'tongue_ti[distributed]')")

# tiny runs: 1 ms step, 40 ms holds (about 0.2 s each once the kernels are loaded)
BASE = {"sequence": "aka", "timing": {"hold": 40, "k_hold": 40}, "solver": {"dt_s": 1e-3}}
AXES = ["k_back.GGp=0:1.5:4"]
_REFERENCE = {}


def reference_rows(batch_size):
    """The in-process sweep's table (computed once per chunk size for the module)."""
    if batch_size not in _REFERENCE:
        _REFERENCE[batch_size] = tongue_ti.sweep(BASE, AXES, batch_size=batch_size)
    return _REFERENCE[batch_size]


def assert_same_table(got, expected):
    # repr writes every float exactly (and tells -0.0 from 0.0), so equal texts are equal bits
    assert [list(row) for row in got] == [list(row) for row in expected]
    assert repr(got) == repr(expected)


def test_the_forms_of_params_give_the_same_runs():
    assert callable(tongue_ti.sweep)  # the function; the module is tongue_ti.studies.sweep
    cfg = Config.from_dict(BASE)
    axes = expand(cfg, ["k_back.GGp=-1:1:3", "newton_iterations=4,10"])
    assert expand(BASE, {"k_back.GGp": [-1, 0, 1.0], "newton_iterations": [4, 10]}) == axes
    assert len(axes) == 6 and axes[1][0] == {"k_back.GGp_shift_mm": -1.0, "newton_iterations": 10}
    # the base's own [sweep] axes are part of the product
    assert expand(cfg.merged(sweep=("k_back.GGp=-1:1:3",)), ["newton_iterations=4,10"]) == axes
    variants = expand("aka", [{"k_back.GGp": 0.1}, {"timing.trans": 20, "chord_check": False}])
    assert [v for v, _ in variants] == [{"k_back.GGp_shift_mm": 0.1},
                                        {"timing.trans_ms": 20.0, "chord_check": False}]
    assert variants[1][1]["timing_ms"].vc_transition_ms == 20.0
    assert variants[1][1]["chord_check"] is False
    parts = chunks(axes, 4)
    assert [[n for n, _, _ in p] for p in parts] == [[0, 1, 2, 3], [4, 5]]
    assert parts[1][0][1:] == axes[4]


@pytest.mark.parametrize("base, params, message", [
    ({"palate": False}, ["k_back.GGp=0:1:2"], "names no sequence"),
    ("aka", [{"k_back.GGp": 1}, "E_max_pa=1e5"], "mixes variants"),
    ("aka", [{"k_back.GGp": -40}], "sweep point k_back.GGp_shift_mm=-40"),
    ("aka", {}, "no sweep parameter"),
    (42, ["k_back.GGp=0:1:2"], "give a Config"),
])
def test_a_bad_sweep_fails_before_running(base, params, message):
    with pytest.raises(ConfigError, match=message):
        tongue_ti.sweep(base, params)


def test_the_in_process_sweep_keeps_every_run_in_order(tmp_path):
    rows = reference_rows(1)
    assert [r["run"] for r in rows] == [0, 1, 2, 3]
    assert [r["k_back.GGp_shift_mm"] for r in rows] == [0.0, 0.5, 1.0, 1.5]
    assert all(r["status"] == "ok" and r["closure_onset_ms"] > 0 for r in rows)
    # the chunking does not change a run (a batch reproduces its runs bit for bit)
    assert_same_table(reference_rows(2), rows)
    cols = table_columns(rows)
    assert cols[:4] == ["run", "k_back.GGp_shift_mm", "status", "sequence"]
    assert cols[-2:] == ["warning", "error"]
    write_csv(rows, tmp_path / "sw.csv")
    assert (tmp_path / "sw.csv").read_text().splitlines()[0] == ",".join(cols)


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cl:
        with distributed.Client(cl) as client:
            yield cl, client


def _die_in_second_chunk_plugin(flag):
    """A worker plugin that ends its worker process (os._exit, as a crash would) once the
    second sweep chunk it runs has simulated its runs, before the chunk returns (the first
    chunk loaded the kernels); only once on the cluster: the worker that creates ``flag``
    writes the chunk's key and its own address there and dies."""
    import importlib

    from distributed import WorkerPlugin

    class DieInSecondChunk(WorkerPlugin):
        name = "die-in-second-chunk"

        def setup(self, worker):
            sim = importlib.import_module("tongue_ti.engine.simulate")  # the module, not simulate()
            real, calls = sim.simulate_batch, []

            def simulate_batch(specs, **kw):
                results = real(specs, **kw)
                calls.append(1)
                if len(calls) == 2:
                    try:
                        fd = os.open(flag, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
                    except FileExistsError:  # another worker died already
                        return results
                    os.write(fd, f"{worker.get_current_task()}\n{worker.address}".encode())
                    os.close(fd)
                    os._exit(1)
                return results

            self.module, self.real = sim, real
            sim.simulate_batch = simulate_batch

        def teardown(self, worker):
            self.module.simulate_batch = self.real

    return DieInSecondChunk()


SWEEP = ["sweep", "aka", "--dt-ms", "1", "--timing", "hold=40,k_hold=40", "--param",
         "k_back.GGp=0:1.5:4", "--out", "sw.csv"]


@needs_dask
def test_a_local_cluster_gives_the_in_process_table(cluster):
    _, client = cluster
    rows = tongue_ti.sweep(BASE, AXES, client=client, batch_size=2)
    assert_same_table(rows, reference_rows(2))


@needs_dask
def test_the_command_on_a_local_cluster_writes_the_in_process_table(tmp_path, run_main):
    # the command in this process (conftest's run_main) starts its own local cluster
    r = run_main(*SWEEP, "--batch-size", "2", "--scheduler", "local:2", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert "4 runs (4 ok, 0 with warnings, 0 failed) in " in r.stdout
    assert " on 2 local Dask workers; wrote sw.csv" in r.stdout
    write_csv(reference_rows(2), tmp_path / "here.csv")
    assert (tmp_path / "sw.csv").read_text() == (tmp_path / "here.csv").read_text()
    assert "--scheduler local:2" in (tmp_path / "sw.config.toml").read_text()


@needs_dask
def test_the_command_on_a_running_scheduler_writes_the_in_process_table(cluster, tmp_path,
                                                                       run_main):
    cl, _ = cluster
    r = run_main(*SWEEP, "--batch-size", "2", "--scheduler", cl.scheduler_address, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert f" on the Dask cluster at {cl.scheduler_address}; wrote sw.csv" in r.stdout
    write_csv(reference_rows(2), tmp_path / "here.csv")
    assert (tmp_path / "sw.csv").read_text() == (tmp_path / "here.csv").read_text()


@needs_dask
def test_a_worker_that_dies_mid_sweep_loses_no_row(cluster, tmp_path):
    _, client = cluster
    flag = tmp_path / "killed"
    client.register_plugin(_die_in_second_chunk_plugin(str(flag)))
    try:
        rows = tongue_ti.sweep(BASE, AXES, client=client, batch_size=1)  # 4 chunks, 2 workers
    finally:
        client.unregister_worker_plugin("die-in-second-chunk")
    assert flag.exists(), "no worker was killed"
    key, dead = flag.read_text().splitlines()
    assert dead not in client.scheduler_info()["workers"]
    # the killed worker's chunk ran again, on another worker process
    story = client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.story(key))
    ran_on = [s for s in story if s[2] == "processing"]
    assert len(ran_on) >= 2, story
    assert_same_table(rows, reference_rows(1))


@pytest.mark.parametrize("scheduler, message", [
    ("tcp://127.0.0.1", "is not a scheduler: give tcp://HOST:PORT"),
    ("http://127.0.0.1:8786", "is not a scheduler"),
    ("local:0", "N of local:N must be 1 to 1024"),
    ("local:two", "is not a scheduler"),
    ("tcp://127.0.0.1:70000", "the port must be 1 to 65535"),
])
def test_a_malformed_scheduler_fails_in_one_line(tmp_path, scheduler, message, run_main):
    r = run_main(*SWEEP, "--scheduler", scheduler, cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and list(tmp_path.iterdir()) == []


def test_without_dask_the_scheduler_option_names_the_extra(tmp_path, run_main, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # `import distributed` fails
    r = run_main(*SWEEP, "--scheduler", "local:2", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip() == ("tongue-ti sweep: error: --scheduler needs dask.distributed, "
                                "which is not installed: pip install 'tongue_ti[distributed]'")
    assert list(tmp_path.iterdir()) == []


@needs_dask
def test_an_unreachable_scheduler_fails_in_one_line(tmp_path, run_main):
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        r = run_main(*SWEEP, "--scheduler", "tcp://127.0.0.1:9", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "tongue-ti sweep: error: cannot reach a Dask scheduler at tcp://127.0.0.1:9 ("), lines
    assert "start one with 'dask scheduler'" in lines[0] and list(tmp_path.iterdir()) == []
