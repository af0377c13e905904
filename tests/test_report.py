"""The report pipeline: papermill execution, HTML pages, index, thumbnails, claims."""
import json
import re

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

pytest.importorskip("papermill")
pytest.importorskip("nbconvert")

import tongue_ti  # noqa: E402
from tongue_ti.paper.claims import Claim, claims_from_json, claims_to_json  # noqa: E402
from tongue_ti.paper.claims_page import collect_claims, render_claims_html  # noqa: E402
from tongue_ti.reports.report import REPORTS, ReportSpec, build_reports, main, run_reports  # noqa: E402

KERNELSPEC = {"name": "python3", "display_name": "Python 3", "language": "python"}


def _notebook(path, *sources):
    cells = [new_markdown_cell(f"# {path.stem}"),
             new_code_cell("quick = False\nclaims_dir = None\nreport_name = None",
                           metadata={"tags": ["parameters"]})]
    cells += [new_code_cell(s) for s in sources]
    nbformat.write(new_notebook(cells=cells, metadata={"kernelspec": KERNELSPEC}), path)


def test_fig01_quick_report(tmp_path, capfd):
    assert any(s.name == "fig01" for s in REPORTS)
    out = tmp_path / "rep"
    failures = run_reports(out_dir=out, only=["fig01"], quick=True, progress=False)
    assert failures == 0
    assert "KeyboardInterrupt" not in capfd.readouterr().err  # the kernel's shutdown is quiet

    page = (out / "fig01.html").read_text(encoding="utf-8")
    assert re.search(r'<img[^>]+src="data:image/png;base64,', page), "no embedded figure"
    # code is present but collapsed: every input sits in a <details> without `open`
    details = re.findall(r"<details[^>]*>", page)
    assert details and all("open" not in d for d in details)
    assert "figure1_mesh" in page
    outside = re.sub(r"<details class=\"tt-code\">.*?</details>", "", page, flags=re.S)
    assert "figure1_mesh" not in outside and 'jp-InputArea-editor" data-type' not in outside
    assert "<script src=" not in page  # nothing loaded from the network
    assert "nodes:" in page and "elements:" in page

    index = (out / "index.html").read_text(encoding="utf-8")
    assert 'href="fig01.html"' in index
    assert "quick=True" in index and tongue_ti.__version__ in index
    assert 'src="thumbs/fig01.png"' in index
    thumb = out / "thumbs" / "fig01.png"
    assert thumb.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "_executed" / "fig01.ipynb").exists()
    assert "_executed/" in (out / ".gitignore").read_text()
    assert not (out / "claims.html").exists()


def test_broken_notebook_does_not_stop_others(tmp_path):
    nbs = tmp_path / "nbs"
    nbs.mkdir()
    _notebook(nbs / "broken.ipynb", "raise RuntimeError('deliberately broken')")
    _notebook(
        nbs / "good.ipynb",
        "import os\nfrom matplotlib.figure import Figure\n%matplotlib inline\n"
        "fig = Figure(figsize=(2, 2)); fig.add_subplot().plot([0, 1], [0, int(scale)]); fig",
        "from tongue_ti.paper.claims import Claim, claims_to_json\n"
        "claims_to_json([Claim('c1', '§2.2.4', 'penetration < 0.1 mm', '0.05 mm', '0.1 mm', True),"
        " Claim('c2', 'Fig 3', 'each muscle alone', holds=None)],"
        " os.path.join(claims_dir, report_name + '.claims.json'))")
    specs = [ReportSpec("broken", "broken.ipynb", {}, "Broken"),
             ReportSpec("good_a", "good.ipynb", {"scale": 1}, "Good A", {"scale": 2}),
             ReportSpec("good_b", "good.ipynb", {"scale": 3}, "Good B")]
    out = tmp_path / "rep"
    summary = build_reports(out, quick=True, progress=False, specs=specs, notebooks_dir=nbs)
    assert summary.failures == 1
    by = {r.name: r for r in summary.results}
    assert by["broken"].status == "failed" and "deliberately broken" in by["broken"].error
    assert by["good_a"].ok and by["good_b"].ok
    assert by["good_a"].parameters == {"scale": 2, "quick": True}  # quick_parameters win
    assert (out / "broken.html").exists()  # the failed page shows the traceback
    assert (out / "thumbs" / "good_b.png").exists()

    index = (out / "index.html").read_text(encoding="utf-8")
    assert 'class="card failed"' in index and "deliberately broken" in index
    assert 'href="claims.html"' in index
    claims = (out / "claims.html").read_text(encoding="utf-8")
    # each claim once, however many reports checked it; the checks inside
    assert claims.count('data-status="holds"') == 1
    assert claims.count('data-status="not-measured"') == 1
    assert claims.count('data-check="holds"') == 2 and claims.count('data-check="not-measured"') == 2

    # the same through run_reports / main: non-zero failures, exit status 1
    assert run_reports(out, only=["broken"], progress=False, specs=specs,
                       notebooks_dir=nbs) == 1
    # a partial run keeps the other cards on the index
    index = (out / "index.html").read_text(encoding="utf-8")
    assert 'href="good_a.html"' in index and 'href="good_b.html"' in index
    assert main(["--out", str(tmp_path / "none"), "--only", "nosuchreport", "--quiet"]) == 2


def test_a_shared_kernel_starts_each_notebook_afresh(tmp_path):
    # build_reports(shared_kernel=True), as the notebooks' test runs them: one kernel process,
    # but a notebook sees no name of the one before, runs in the notebooks' folder and counts
    # its cells from 1; a notebook that kills its kernel fails alone, the next gets a new one
    nbs = tmp_path / "nbs"
    nbs.mkdir()
    pid = tmp_path / "pid"
    _notebook(nbs / "defines.ipynb", f"import os\nleaked = 1\nos.chdir('/')\n"
                                     f"open({str(pid)!r}, 'w').write(str(os.getpid()))")
    _notebook(nbs / "uses.ipynb",
              "import os\nfrom pathlib import Path\n"
              f"same = int(open({str(pid)!r}).read()) == os.getpid()\n"
              f"assert Path.cwd() == Path({str(nbs)!r}), Path.cwd()\n"
              "assert 'leaked' not in globals() and 'matplotlib' not in globals()",
              "print('same kernel' if same else 'new kernel')")
    _notebook(nbs / "dies.ipynb", "import os\nos._exit(1)")
    specs = [ReportSpec("defines", "defines.ipynb", {}, "D"), ReportSpec("uses", "uses.ipynb", {}, "U"),
             ReportSpec("dies", "dies.ipynb", {}, "X"), ReportSpec("again", "uses.ipynb", {}, "A")]
    out = tmp_path / "rep"
    summary = build_reports(out, quick=True, progress=False, specs=specs, notebooks_dir=nbs,
                            shared_kernel=True)
    assert [r.status for r in summary.results] == ["ok", "ok", "failed", "ok"], \
        [(r.name, r.error) for r in summary.results]
    for name, kernel in (("uses", "same kernel"), ("again", "new kernel")):
        nb = nbformat.read(out / "_executed" / f"{name}.ipynb", as_version=4)
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert [c.execution_count for c in code][0] == 1
        assert code[-1].outputs[0]["text"].strip() == kernel, name


def test_main_exit_status(tmp_path, monkeypatch):
    nbs = tmp_path / "nbs"
    nbs.mkdir()
    _notebook(nbs / "broken.ipynb", "1/0")
    import tongue_ti.reports.report as rep

    monkeypatch.setattr(rep, "REPORTS", [ReportSpec("broken", "broken.ipynb", {}, "B")])
    monkeypatch.setattr(rep, "NOTEBOOKS_DIR", nbs)
    assert rep.main(["--out", str(tmp_path / "rep"), "--quiet"]) == 1


def test_only_prefix_selection():
    from tongue_ti.reports.report import select_reports

    specs = [ReportSpec("fig06_aka", "v.ipynb", {"sequence": "aka"}),
             ReportSpec("fig06_uku", "v.ipynb", {"sequence": "uku"}),
             ReportSpec("fig09", "w.ipynb")]
    assert [s.name for s in select_reports(specs, ["fig06"])] == ["fig06_aka", "fig06_uku"]
    assert [s.name for s in select_reports(specs, ["fig09", "fig06_uku"])] == ["fig06_uku",
                                                                                 "fig09"]
    assert len(select_reports(specs, None)) == 3
    with pytest.raises(ValueError):
        select_reports(specs, ["fig99"])
    with pytest.raises(ValueError):
        select_reports(specs + [ReportSpec("fig09", "x.ipynb")], None)


def test_claims_html_statuses(tmp_path):
    claims = [Claim("slide_a", "§3.3.1.3", "slide ≈ 5 mm for [a]", "4.8 mm", "±1 mm", True),
              Claim("ika_back", "§3.2.2", "backward slide ≈ 2 mm", "0.3 mm", "±1 mm", False),
              Claim("fig3", "Fig 3", "each muscle alone <deforms>", "", "", None),
              Claim.from_dict({"id": "odd", "section": "x", "paper_statement": "s",
                               "holds": "yes"})]  # not a bool: not measured
    assert claims[3].holds is None
    page = render_claims_html(claims, tmp_path / "claims.html", title="Claims").read_text()
    rows = re.findall(r'<tr class="([a-z-]+)" data-status="([a-z-]+)"', page)
    assert [r[1] for r in rows] == ["holds", "fails", "not-measured", "not-measured"]
    assert "does not hold" in page and "not measured" in page
    assert "&lt;deforms&gt;" in page  # escaped

    path = claims_to_json(claims, tmp_path / "claims" / "figX.claims.json")
    assert claims_from_json(path) == claims
    assert json.loads(path.read_text())["claims"][0]["id"] == "slide_a"
    merged = collect_claims(tmp_path / "claims", tmp_path / "merged.html")
    text = merged.read_text()
    assert text.count('data-status="holds"') == 1 and "figX" in text
    assert collect_claims(tmp_path / "empty") is None


def test_the_kernel_is_not_interrupted_when_it_is_shut_down():
    # jupyter_client interrupts (SIGINT) before a shutdown request: a kernel still flushing its
    # last message then printed "KeyboardInterrupt caught in kernel" after a run of ok pages
    import asyncio

    from tongue_ti.reports.report import quiet_shutdown_kernel_manager

    Manager = quiet_shutdown_kernel_manager()
    km = Manager(kernel_name="python3")
    sent = []

    async def signal_kernel(signum):
        sent.append(signum)

    km._async_signal_kernel = signal_kernel
    km.shutting_down = True
    asyncio.run(km._async_interrupt_kernel())
    assert sent == []
    km.shutting_down = False  # a cell timeout still interrupts (here: no kernel to interrupt)
    with pytest.raises(RuntimeError, match="No kernel is running"):
        asyncio.run(km._async_interrupt_kernel())


def test_index_page_escapes_what_it_shows(tmp_path):
    # the page comes from templates/reports_index.html.j2 (autoescaped)
    from tongue_ti.reports.report import ReportResult, write_index

    cards = [ReportResult(name="fig01", title="Figure <1>", notebook="fig01.ipynb",
                          parameters={"sequence": "<aka>"}, quick=True, status="ok", seconds=1.34,
                          html="fig01.html", thumbnail="thumbs/fig01.png"),
             ReportResult(name="broken", title="", notebook="b.ipynb", parameters={},
                          quick=True, status="failed", seconds=0.5, error="ValueError: <bad>")]
    page = write_index(tmp_path, cards, quick=True, claims=None).read_text(encoding="utf-8")
    assert '<h2><a href="fig01.html">Figure &lt;1&gt;</a></h2>' in page
    assert "<code>sequence=&#39;&lt;aka&gt;&#39;</code>" in page and "1.3 s" in page
    assert '<article class="card failed" id="broken">\n<div class="nothumb">no figure</div>' in page
    assert '<div class="err">ValueError: &lt;bad&gt;</div>' in page
    assert '<span class="muted">defaults</span>' in page and "2 reports, 1 failed." in page
    assert "claims.html" not in page


def test_notebook_tables_come_from_the_template_and_escape_their_cells():
    import pytest

    from tongue_ti.templating import html_table

    page = html_table(["phase", "d <ms>"], [["onset", 1.5], ["<b>x</b>", "a & b"]],
                      footer=["total", "3"], row_classes=["p", "q"])
    assert "<th>d &lt;ms&gt;</th>" in page and "<td>1.5</td>" in page
    assert "&lt;b&gt;x&lt;/b&gt;" in page and "a &amp; b" in page
    assert '<tr class="q">' in page and "<tfoot><tr><td><b>total</b></td>" in page
    with pytest.raises(ValueError, match="row_classes"):
        html_table(["a"], [[1], [2]], row_classes=["one"])
    # no report notebook writes HTML markup itself
    import json
    from pathlib import Path

    for nb in sorted((Path(__file__).parent.parent / "notebooks").glob("*.ipynb")):
        code = "".join("".join(c["source"]) for c in json.loads(nb.read_text())["cells"]
                       if c["cell_type"] == "code")
        assert "<table" not in code and "<tr" not in code, nb.name
