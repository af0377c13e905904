"""Fault injection (issue 27): signals at several points of a simulate and a sweep, a disk that
fills up, a damaged equilibrium-cache entry, two processes writing one --out.  After each, every
output is complete and loadable or absent, no temporary file is left, and the exit code is the
documented one (README, Exit codes).

Each case is one ``tongue-ti`` process (eight in all, a few seconds each).  The signals come
from the outside (a timer thread, or this test for the startup case) at a chosen point, which a
small driver (``DRIVER``) arms by wrapping one function of the package."""
import csv
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tongue_ti import SimulationResult
from tongue_ti.engine.config import read_config
from tongue_ti.runtime import cache_dir

pytestmark = pytest.mark.faults

SHORT = ["--dt-ms", "1", "--timing", "hold=60,k_hold=60"]  # 240 ms of speech, 1 ms steps

DRIVER = r"""
import importlib, os, signal, sys, threading
mode, arg = sys.argv.pop(1).split(":")
import tongue_ti.cli as cli

def send():
    os.kill(os.getpid(), getattr(signal, arg))

if mode == "run":  # the signal 0.5 s into the simulation proper (not a settle)
    S = importlib.import_module("tongue_ti.engine.simulate")
    class Timed(S.Simulator):
        def __init__(self, *a, n_records=1, **k):
            super().__init__(*a, n_records=n_records, **k)
            self.timed = n_records > 1  # a settle records nothing
        def run(self, *a, **k):
            if self.timed:
                threading.Timer(0.5, send).start()
            return super().run(*a, **k)
    S.Simulator = Timed
elif mode == "write":  # the signal once the first output is written, before the commit
    X = importlib.import_module("tongue_ti.engine.export")
    real = X.write_csv
    def write_csv(*a, **k):
        out = real(*a, **k)
        send()
        return out
    X.write_csv = write_csv
elif mode == "chunk":  # the signal while the second chunk of a sweep runs
    W = sys.modules["tongue_ti.studies.sweep"]
    real, calls = W.run_chunk, []
    def run_chunk(chunk):
        calls.append(1)
        if len(calls) == 2:
            threading.Timer(0.1, send).start()
        return real(chunk)
    W.run_chunk = run_chunk
elif mode == "fill":  # the disk fills up once the first rows are on it
    real = cli.RowJournal.add
    def add(self, rows):
        real(self, rows)
        if self.kept and not os.path.exists("fill"):
            with open("fill", "wb") as fh:
                try:
                    while True:
                        fh.write(b"\0" * 65536)
                        fh.flush()
                except OSError:
                    pass
    cli.RowJournal.add = add
elif mode == "devfull":  # where no tmpfs can be mounted: the CLI's files go to /dev/full
    import builtins
    real = cli.RowJournal.add
    def full_open(file, mode="r", *a, **k):
        return builtins.open("/dev/full" if "w" in mode or "a" in mode else file, mode, *a, **k)
    def add(self, rows):
        real(self, rows)
        if self.kept:
            # the sweep command's own open(): the journal and the final table
            sys.modules["tongue_ti.cli.sweep"].open = full_open
    cli.RowJournal.add = add
sys.exit(cli.main(sys.argv[1:]))
"""


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """A fresh equilibrium cache (the kernels' cache is the usual one, linked in)."""
    home = tmp_path_factory.mktemp("xdg")
    (home / "tongue_ti").mkdir()
    kernels = cache_dir()
    kernels.mkdir(parents=True, exist_ok=True)
    (home / "tongue_ti" / "taichi").symlink_to(kernels, target_is_directory=True)
    out = dict(os.environ, XDG_CACHE_HOME=str(home), MPLBACKEND="Agg",
               ENABLE_TAICHI_HEADER_PRINT="0", TI_SKIP_VERSION_CHECK="on")
    out.pop("TONGUE_TI_DEBUG", None)
    return out


def cli_command(mode=None):
    return [sys.executable, "-c", DRIVER, mode] if mode else [sys.executable, "-m", "tongue_ti.cli"]


def default_signals():
    """In the child before exec: SIGINT and SIGTERM as a terminal's child gets them.  A test run
    started in the background (``cmd &``, nohup) inherits SIGINT ignored, and the CLI rightly
    keeps a signal it was started ignoring ignored, so the children must not inherit that."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def run(args, cwd, env, mode=None, timeout=300):
    return subprocess.run([*cli_command(mode), *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout,
                          preexec_fn=default_signals)


def files_under(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if not p.is_dir())


def no_temporary_files(folder):
    left = [f for f in files_under(folder) if os.path.basename(f).startswith(".")
            or ".tmp" in f or f.endswith(".bak")]
    assert left == [], left


def one_line(stderr):
    assert "Traceback" not in stderr, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    return lines[0]


def read_rows(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


# -- two processes, one --out; then damaged cache entries (this fills the cache for the rest) --
def test_two_processes_writing_one_out_then_a_damaged_cache(tmp_path, env):
    procs = [subprocess.Popen([*cli_command(), "simulate", "aka", *SHORT, "--out", "r.npz",
                               "--quiet"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, preexec_fn=default_signals)
             for _ in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    assert files_under(tmp_path) == ["r.config.toml", "r.npz"]  # no temporary or backup file
    result = SimulationResult.load(tmp_path / "r.npz")
    assert result.ok and result.sequence == "aka" and len(result.time_s) == 241
    assert read_config(tmp_path / "r.config.toml").timing.k_hold_ms == 60

    # the two settled [a] into the fresh cache: now its entries are damaged
    folder = os.path.join(env["XDG_CACHE_HOME"], "tongue_ti", "equilibria")
    entries = sorted(os.path.join(folder, f) for f in os.listdir(folder) if f.endswith(".npz"))
    assert entries
    for k, path in enumerate(entries):  # one truncated, the others empty
        data = open(path, "rb").read()
        open(path, "wb").write(data[: len(data) // 2] if k == 0 else b"")
    r = run(["simulate", "aka", *SHORT, "--out", "r.npz", "--quiet"], tmp_path, env)
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert "Traceback" not in r.stderr and len(lines) == len(entries) <= 2, r.stderr
    assert all(line.startswith("tongue-ti simulate: warning: the equilibrium cache entry ")
               and "is damaged" in line for line in lines)
    assert SimulationResult.load(tmp_path / "r.npz").ok
    # settled again and rewritten whole, with no temporary file beside
    assert all(os.path.exists(p) and os.path.getsize(p) > 1000 for p in entries)
    assert not [f for f in os.listdir(folder) if not f.endswith(".npz") or f.startswith(".")]


# -- signals ---------------------------------------------------------------------------------
def test_ctrl_c_while_starting(tmp_path, env):
    p = subprocess.Popen([*cli_command(), "simulate", "aka", *SHORT, "--out", "r.npz"],
                         cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, preexec_fn=default_signals)
    time.sleep(0.15)  # in the package's imports (they take about 0.2 s)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "interrupted" in one_line(err)
    assert files_under(tmp_path) == []


def test_sigterm_during_the_run_keeps_the_partial(tmp_path, env):
    r = run(["simulate", "aka", "--dt-ms", "1", "--timing", "hold=300,k_hold=300", "--out",
             "r.npz", "--csv", "out", "--keep-partial"], tmp_path, env, mode="run:SIGTERM")
    assert r.returncode == 143, r.stderr
    line = one_line(r.stderr)
    assert "terminated (SIGTERM) at t = " in line and "r.partial.npz" in line, line
    assert files_under(tmp_path) == ["out/aka.partial.config.toml", "out/aka.partial.csv",
                                     "out/aka_ema.partial.csv", "r.partial.config.toml",
                                     "r.partial.npz"]
    part = SimulationResult.load(tmp_path / "r.partial.npz")
    assert part.partial and not part.ok and 1 <= len(part.time_s) < 961
    assert part.quality_warnings()[0].startswith("partial: terminated (SIGTERM) at t = ")
    assert "terminated (SIGTERM)" in (tmp_path / "out" / "aka.partial.csv").read_text()


def test_ctrl_c_while_writing_writes_nothing(tmp_path, env):
    (tmp_path / "r.npz").write_bytes(b"an earlier result")
    r = run(["simulate", "aka", *SHORT, "--out", "r.npz", "--csv", "out", "--plot", "p.png"],
            tmp_path, env, mode="write:SIGINT")
    assert r.returncode == 130, r.stderr
    assert "interrupted; no result written" in one_line(r.stderr)
    # the outputs of one command go together or not at all; the earlier file is untouched
    assert files_under(tmp_path) == ["r.npz"]
    assert (tmp_path / "r.npz").read_bytes() == b"an earlier result"


def test_sigterm_during_a_sweep_keeps_the_finished_rows(tmp_path, env):
    r = run(["sweep", "aka", *SHORT, "--param", "k_back.GGp=0:3:4", "--batch-size", "1",
             "--out", "sw.csv", "--quiet"], tmp_path, env, mode="chunk:SIGTERM")
    assert r.returncode == 143, r.stderr
    line = one_line(r.stderr)
    # the signal comes 0.1 s into the second run; a loaded machine may finish that run first
    match = re.search(r"terminated \(SIGTERM\) after ([123]) of 4 runs", line)
    assert match and "sw.csv is untouched" in line, line
    assert files_under(tmp_path) == ["sw.partial.config.toml", "sw.partial.csv"]
    rows = read_rows(tmp_path / "sw.partial.csv")
    done = int(match.group(1))
    assert [row["status"] for row in rows] == ["ok"] * done + ["not run"] * (4 - done)
    assert float(rows[0]["closure_onset_ms"]) > 0
    assert read_config(tmp_path / "sw.partial.config.toml").sequence == "aka"


# -- a full disk -----------------------------------------------------------------------------
def tmpfs_works(folder):
    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o size=64k tmpfs "
                            f"{folder}"], capture_output=True, text=True)
    return probe.returncode == 0


def test_a_disk_that_fills_up_during_a_sweep(tmp_path, env):
    """On a 1 MiB tmpfs of its own (a private mount namespace; root or user namespaces), filled
    up once the first row is on it; where no tmpfs can be mounted, the command's writes go to
    /dev/full from then on."""
    sweep = ["sweep", "aka", *SHORT, "--param", "k_back.GGp=0:2:3", "--batch-size", "1",
             "--out", "sw.csv", "--quiet"]
    if tmpfs_works(tmp_path):
        disk, after = tmp_path / "disk", tmp_path / "after"
        disk.mkdir()
        args = " ".join(shlex.quote(str(a)) for a in [*cli_command("fill:-"), *sweep])
        script = (f"mount -t tmpfs -o size=1m tmpfs {disk} && cd {disk} && {{ {args}; echo $? > "
                  f"{tmp_path}/rc; }}; rm -f fill; cp -a {disk} {after}")
        r = subprocess.run(["unshare", "-rm", "sh", "-c", script], env=env, capture_output=True,
                           text=True, timeout=300, preexec_fn=default_signals)
        assert (tmp_path / "rc").exists(), r.stderr
        rc = int((tmp_path / "rc").read_text())
    else:
        after = tmp_path
        r = run(sweep, tmp_path, env, mode="devfull:-")
        rc = r.returncode
    assert rc == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert "Traceback" not in r.stderr and lines, r.stderr
    # the rows after the first may or may not fit in the journal's last page: a warning if not
    assert all(line.startswith("tongue-ti sweep: warning: cannot write") for line in lines[:-1])
    last = lines[-1]
    assert last.startswith("tongue-ti sweep: error: cannot write 'sw.csv'"), last
    assert "No space left on device" in last and re.search(
        r"the (1 finished row is|[23] finished rows are) in sw.partial.csv", last), last
    assert files_under(after) == ["sw.partial.config.toml", "sw.partial.csv"]
    rows = read_rows(after / "sw.partial.csv")  # whole rows, as many as the message says
    n = int(re.search(r"the (\d) finished", last).group(1))
    assert len(rows) == n >= 1 and all(row["status"] == "ok" for row in rows)
    assert np.isfinite([float(row["closure_onset_ms"]) for row in rows]).all()
