"""Every registered report notebook executes in quick mode (papermill) without failure.

Part of ``make test``, so a broken notebook fails CI.  The notebooks run in one Jupyter kernel,
its namespace reset before each (``build_reports(shared_kernel=True)``; test_report.py checks
that a notebook still sees nothing of the one before): a kernel of its own per notebook paid
the imports and the Taichi kernels' build 23 times.
"""
import json

import pytest

pytest.importorskip("papermill")
pytest.importorskip("nbconvert")

from tongue_ti.reports.report import REPORTS, NOTEBOOKS_DIR, build_reports  # noqa: E402


def test_every_registered_notebook_exists():
    names = [s.name for s in REPORTS]
    assert len(names) == len(set(names))
    for spec in REPORTS:
        assert (NOTEBOOKS_DIR / spec.notebook).is_file(), spec.notebook
        nb = json.loads((NOTEBOOKS_DIR / spec.notebook).read_text(encoding="utf-8"))
        tagged = [c for c in nb["cells"] if "parameters" in c.get("metadata", {}).get("tags", [])]
        assert len(tagged) == 1, spec.notebook
        src = "".join(tagged[0]["source"])
        for p in ("quick", "claims_dir", "report_name", *spec.parameters, *spec.quick_parameters):
            assert f"{p} =" in src, (spec.notebook, p)
        assert all(not c.get("outputs") for c in nb["cells"] if c["cell_type"] == "code")


def test_all_notebooks_run_quick(tmp_path):
    summary = build_reports(out_dir=tmp_path, quick=True, progress=False, shared_kernel=True)
    failed = [(r.name, r.error) for r in summary.results if not r.ok]
    assert summary.failures == 0, failed
    assert len(summary.results) == len(REPORTS)
    assert summary.claims is not None and summary.claims.exists()
    # the pages work offline and print plain numbers
    import re

    from pathlib import Path

    from tongue_ti.runtime import PACKAGE_DIR

    # a local path, not the same letters inside an embedded image's base64
    local = [re.compile(r"(?<![A-Za-z0-9+/])" + re.escape(str(p)))
             for p in (tmp_path, PACKAGE_DIR.parent, Path.home())]
    for page in [*tmp_path.glob("*.html")]:
        text = page.read_text(encoding="utf-8")
        assert not re.search(r"(href|src)=[\"']?https?://", text), page.name
        assert not re.search(r"np\.(float|int)\d*\(", text), page.name
        # no local path on a page (issue 31): the output folder, the repository, the home
        assert not [p.pattern for p in local if p.search(text)], page.name
