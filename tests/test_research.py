"""The research scripts (research/*.py) stay runnable: every one answers ``--help`` (argparse, exit 0)
without starting Taichi, is listed in the index research/README.md, and imports the installed
package instead of editing ``sys.path``.  No simulation runs here."""
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
RESEARCH = ROOT / "research"
SCRIPTS = sorted(RESEARCH.glob("*.py"))
ENV = {**os.environ, "ENABLE_TAICHI_HEADER_PRINT": "0", "TI_SKIP_VERSION_CHECK": "on", "MPLBACKEND": "Agg"}

# One process runs every script's --help as ``python research/X.py --help`` would (its folder first
# on the path, run as __main__) and reports, per script, the exit status and whether Taichi started.
_PROBE = r"""
import contextlib, io, runpy, sys
for path in sys.argv[1:]:
    sys.argv = [path, "--help"]
    sys.path.insert(0, path.rsplit("/", 1)[0])
    out, code = io.StringIO(), None
    try:
        with contextlib.redirect_stdout(out):
            runpy.run_path(path, run_name="__main__")
    except SystemExit as e:
        code = e.code
    finally:
        sys.path.pop(0)
    ti = sys.modules.get("taichi")
    started = ti is not None and ti.lang.impl.get_runtime().prog is not None
    print(f"{path}\t{code}\t{started}", file=sys.__stderr__)
    if started:  # so that the next script is judged on its own
        sys.modules["tongue_ti"].reset() if "tongue_ti" in sys.modules else ti.reset()
"""


@pytest.fixture(autouse=True)
def taichi_cpu_f64():
    """Overrides conftest's per-test Taichi start: these tests run only subprocesses."""
    yield


def _help(script):
    return subprocess.run([sys.executable, str(script.relative_to(ROOT)), "--help"], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def helps():
    """``python research/X.py --help`` of every script, two at a time."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip(SCRIPTS, pool.map(_help, SCRIPTS)))


def test_there_are_research_scripts():
    assert len(SCRIPTS) >= 10 and (RESEARCH / "README.md").exists()


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_help_exits_0_with_usage(script, helps):
    r = helps[script]
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.startswith(f"usage: {script.name}"), r.stdout[:500]


def test_help_starts_no_taichi():
    r = subprocess.run([sys.executable, "-c", _PROBE, *[str(s) for s in SCRIPTS]], cwd=ROOT, env=ENV,
                       capture_output=True, text=True, timeout=300)
    rows = [line.split("\t") for line in r.stderr.splitlines() if line.count("\t") == 2]
    assert [Path(p) for p, _, _ in rows] == SCRIPTS, r.stderr[-2000:]
    assert all(code in ("0", "None") for _, code, _ in rows), rows
    assert [p for p, _, started in rows if started != "False"] == []


def test_every_script_is_in_the_index():
    index = (RESEARCH / "README.md").read_text()
    assert [s.name for s in SCRIPTS if f"`{s.name}`" not in index] == []


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_no_sys_path_edits(script):
    text = script.read_text()
    assert not re.search(r"sys\.path\s*(\.\s*(insert|append|extend)\b|\+?=|\[)", text)
