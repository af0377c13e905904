"""``make docs``: the API reference that pdoc writes from the package's docstrings.

The test runs the Makefile's own pdoc command (its flags and its module list, the output
folder swapped for a temporary one) and checks that every listed module got its page and that
pdoc could import every module.  Skipped where pdoc is not installed (``pip install -e
".[docs]"``; the dev extra has it)."""
import importlib.util
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "ENABLE_TAICHI_HEADER_PRINT": "0", "TI_SKIP_VERSION_CHECK": "on",
       "MPLBACKEND": "Agg"}


@pytest.fixture(autouse=True)
def taichi_cpu_f64():
    """Overrides conftest's per-test Taichi start: pdoc runs in a subprocess."""
    yield


def _makefile_docs_command(out_dir):
    """The recipe line of ``make docs`` that runs pdoc, as an argument list writing to
    ``out_dir``, and the modules it documents."""
    text = (ROOT / "Makefile").read_text().replace("\\\n", " ")
    modules = re.search(r"^API_MODULES\s*:=\s*(.+)$", text, re.M).group(1).split()
    recipe = text[text.index("\ndocs:"):].split("\n\n")[0]
    line = next(ln.strip() for ln in recipe.splitlines() if "-m pdoc" in ln)
    assert "-o docs/api" in line and "$(API_MODULES)" in line, line
    line = line.replace("-o docs/api", f"-o {shlex.quote(str(out_dir))}")
    line = line.replace("$(API_MODULES)", " ".join(modules))
    argv = shlex.split(line)
    assert argv[0] == "$(PY)", line
    return [sys.executable, *argv[1:]], modules


def test_the_api_reference_is_git_ignored():
    assert "docs/api/" in (ROOT / ".gitignore").read_text().splitlines()


@pytest.mark.skipif(importlib.util.find_spec("pdoc") is None,
                    reason="pdoc is not installed (pip install -e '.[docs]')")
def test_make_docs_writes_the_api_reference(tmp_path):
    out = tmp_path / "api"
    argv, modules = _makefile_docs_command(out)
    r = subprocess.run(argv, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    for failure in ("Cannot find spec", "Couldn't import", "Error loading", "Traceback"):
        assert failure not in r.stderr, r.stderr[-3000:]
    assert (out / "tongue_ti.html").is_file() and (out / "index.html").is_file()
    missing = [m for m in modules if not (out / (m.replace(".", "/") + ".html")).is_file()]
    assert missing == []
    page = (out / "tongue_ti.html").read_text()
    # the names of tongue_ti.__all__ are documented on the package's page
    for name in ("SimulationResult", "TongueModel", "ModelParams", "simulate", "simulate_batch"):
        assert f'id="{name}"' in page, name
