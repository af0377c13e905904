"""The pages' tables and flags (issue 31 item 5), without simulation: failed runs as point /
time / node / cause, the speakers' flags, no local path on a page, the Figures 12-13 outcome."""
from pathlib import Path

import nbformat
import numpy as np

from tongue_ti.reports.pages import first_png, scrub_paths
from tongue_ti.runtime import PACKAGE_DIR, display_path
from tongue_ti.studies.speaker_flags import calibration_summary, row_flags
from tongue_ti.studies.stability import failure_fields


def test_a_failure_message_gives_time_node_and_cause():
    msg = ("stopped at t = 183.50 ms: a Newton step diverged, node 129 (column 9, row 12) moving "
           "at 3.1e+04 mm/s (limit max_speed_mm_s)")
    assert failure_fields(msg) == ("183.50 ms", "node 129", "a Newton step diverged")
    t, where, cause = failure_fields("failed at t = 20.00 ms: element 181 (column 15, row 1) is "
                                     "crushed or inverted (area ratio -0.010)")
    assert (t, where, cause) == ("20.00 ms", "element 181", "an element crushed or inverted")
    assert failure_fields("something else entirely")[2] == "something else entirely"


def test_speaker_rows_are_flagged():
    short = {"closure_duration_ms": 0.36, "closure_columns": [9]}
    tip = {"closure_duration_ms": 80.0, "closure_columns": [15, 16]}
    fine = {"closure_duration_ms": 80.0, "closure_columns": [9, 10]}
    assert row_flags(short) == ["closure lasts only 0.4 ms"]
    assert row_flags(tip) == ["closed by the tongue tip (column 16)"]
    assert row_flags(fine) == []
    lam = {"GGp": 50.0, "STY": 31.8}
    doc = {"targets": {"k_front": {"lambda_mm": lam}, "k_back": {"lambda_mm": dict(lam)},
                       "a": {"calibrated": False, "failure": "x"}}}
    cal = calibration_summary(doc)
    assert cal["identical_k"] is True and cal["not_calibrated"] == {"a": "x"}
    assert row_flags(fine, cal) == ["front and back [k] targets identical (uncalibrated [k])"]
    assert row_flags(fine, {"not_calibrated": {"k_back": "quick"}}) == ["k_back not calibrated"]


def test_no_local_path_reaches_a_page(tmp_path):
    out = tmp_path / "reports"
    nb = nbformat.v4.new_notebook()
    injected = nbformat.v4.new_code_cell(f'claims_dir = "{out / "claims"}"\nquick = True')
    injected.metadata["tags"] = ["injected-parameters"]
    cell = nbformat.v4.new_code_cell("print(path)")
    cell.outputs = [nbformat.v4.new_output(
        "stream", name="stdout",
        text=f"speaker: {PACKAGE_DIR.parent / 'x.xml'}; cache {Path.home() / '.cache' / 'y'}\n")]
    nb.cells = [injected, cell]
    scrub_paths(nb, out)
    assert nb.cells[0].source.startswith('claims_dir = "claims"')
    text = nb.cells[1].outputs[0]["text"]
    assert str(PACKAGE_DIR.parent) not in text and str(Path.home()) not in text
    assert "<repository>/x.xml" in text and "~/.cache/y" in text
    assert display_path(PACKAGE_DIR / "data" / "targets.json") == "./tongue_ti/data/targets.json"
    assert display_path("/nowhere/at/all.xml") == "all.xml"


def test_the_thumbnail_is_the_main_figure():
    import base64

    def png_cell(data, tags=()):
        c = nbformat.v4.new_code_cell("fig")
        c.outputs = [nbformat.v4.new_output("display_data",
                                            data={"image/png": base64.b64encode(data).decode()})]
        if tags:
            c.metadata["tags"] = list(tags)
        return c

    nb = nbformat.v4.new_notebook()
    nb.cells = [png_cell(b"first"), png_cell(b"main", ["main-figure"])]
    assert first_png(nb) == b"main"
    nb.cells = nb.cells[:1]
    assert first_png(nb) == b"first"


def test_a_search_without_boundary_says_so_plainly():
    from tongue_ti import paper
    from tongue_ti.model import TongueModel

    lam = np.full(7, 50.0)
    rev = paper.ReversalSearch(
        sequence="iki", direction="forward", target_name="k_front",
        shifts_mm=np.array([0.0, 0.7, 1.3]), forward_mm=np.array([-1.5, -1.2, -0.8]),
        basis=["closure"] * 3, original_lambda_mm=lam, boundary_index=None,
        boundary_shift_mm=float("nan"), boundary_lambda_mm=None, constriction_x_mm=86.2,
        boundary_constriction_x_mm=float("nan"), constriction_shift_mm=float("nan"),
        pns_x_mm=93.0, results=[object()] * 3)
    text = rev.outcome_text(TongueModel.default().muscles.rest_lambda_mm())
    assert "there is no boundary target" in text and "nan" not in text
    assert "up to 1.30 mm" in text and "-0.80 mm at the largest shift" in text
