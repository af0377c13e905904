"""The mass/damping sensitivity sweep (tongue_ti.studies.sensitivity): structure, the default's mark, the
verdict table's robustness, and failures recorded instead of raised.  Slide values are not
asserted (the targets are recalibrated elsewhere)."""
import importlib
import re

import numpy as np
import pytest

from tongue_ti.reports import figures

from tongue_ti.studies import sensitivity
from tongue_ti.paper.claims import Claim
from tongue_ti.model import ModelParams, TongueModel
from tongue_ti.engine.simulate import RunSpec, SimulationDiverged


def test_sweep_structure_and_default_mark():
    d = ModelParams()
    sens = sensitivity.mass_damping_sensitivity(
        (d.inertia_width_mm,), (d.rayleigh_alpha_per_s, 40.0), quick=True, sequences=("aka",))
    assert len(sens.combinations) == 2
    assert sens.default_index == 0
    assert [c.combination.default for c in sens.combinations] == [True, False]
    assert sens.combinations[0].combination.mass_g == pytest.approx(TongueModel.default().mass_g)
    for c in sens.combinations:
        assert c.error == ""
        m = c.measures["aka"]
        assert m.ok and m.error == ""
        assert np.isfinite(m.peak_speed_mm_s) and m.peak_speed_mm_s > 0
        assert m.node3_loop in ("counter-clockwise", "clockwise")
        assert isinstance(m.node3_forward_slide_mm, float)
        assert c.claims and all(isinstance(cl, Claim) for cl in c.claims)
    rows = sens.verdict_table()
    assert [r["id"] for r in rows] == sens.claim_ids()
    for r in rows:
        assert len(r["verdicts"]) == len(r["cells"]) == 2
        measured = [v for v in r["verdicts"] if v != "not-measured"]
        if not measured:
            assert r["robust"] is None
        else:
            assert r["robust"] is (len(set(r["verdicts"])) == 1)
    # [aka] alone measures contact, forces and the mesh check; the others need more sequences
    ids = {r["id"]: r for r in rows}
    assert ids["contact_penetration"]["verdicts"][0] in ("holds", "fails")
    assert ids["slide_v1_a"]["robust"] is None
    slides = sens.slide_table()
    assert len(slides) == 2 and slides[0]["default"] and not slides[1]["default"]
    assert list(slides[0]["slides_mm"]) == ["aka"] and slides[0]["failed"] == {}
    assert sens.slide_grid_mm("aka").shape == (1, 2)
    page = sens.verdict_html()
    assert page.count("<th title=") + page.count('<th class="sv-default" title=') == 2
    assert "default" in page and "robust" in page
    assert "default" in sens.slide_html()
    for html in (page, sens.slide_html()):  # one class attribute per cell
        assert not re.search(r'class="[^"]*"\s+class=', html)
    assert 'class="sv-' in page and " sv-default" in page
    fig = figures.figure_sensitivity(sens)
    assert len(fig.axes) == 1


def _fake_batch(calls):
    """simulate_batch stand-in: a whole-batch error at α = 40, every run diverged otherwise."""

    def fake(specs, *, model=None, on_failure="raise"):
        assert on_failure == "return"
        specs = [RunSpec.from_any(s) for s in specs]
        calls.append(specs)
        if specs[0].model.params.rayleigh_alpha_per_s == 40.0:
            raise RuntimeError("boom: the batch could not start")
        return [SimulationDiverged(f"{s.sequence} diverged at t = 0.2 s") for s in specs]

    return fake


def test_failed_runs_are_recorded_not_raised(monkeypatch):
    calls = []
    # the module whose simulate_batch sensitivity calls
    monkeypatch.setattr(importlib.import_module("tongue_ti.engine.simulate"), "simulate_batch",
                        _fake_batch(calls))
    sens = sensitivity.mass_damping_sensitivity((25.0, 0.0), (15.0, 40.0),
                                                sequences=("aka", "iki"))
    assert len(sens.combinations) == 4
    assert len(calls) == 2  # the two combinations of width 25 mm; one batch each
    assert all(len(specs) == 2 for specs in calls)
    assert sens.default_index is None  # the grid misses the shipped 35 mm, 15 1/s
    diverged, broken, bad_w1, bad_w2 = sens.combinations
    assert diverged.error == "" and diverged.failed_sequences == ["aka", "iki"]
    assert "diverged" in diverged.measures["aka"].error
    assert not np.isfinite(diverged.measures["aka"].node3_forward_slide_mm)
    assert diverged.claims and all(c.holds is None for c in diverged.claims)
    assert all("failed run(s): [aka], [iki]" in c.measured for c in diverged.claims)
    assert "boom" in broken.error and broken.claims == []
    assert all(not m.ok and "boom" in m.error for m in broken.measures.values())
    assert "inertia_width_mm" in bad_w1.error and "inertia_width_mm" in bad_w2.error
    rows = sens.verdict_table()
    assert rows and all(r["robust"] is None for r in rows)
    assert all(r["verdicts"][1:] == ["not-measured"] * 3 for r in rows)
    table = sens.slide_table()
    assert "aka" in table[0]["failed"] and "boom" in table[1]["error"]
    assert "failed" in sens.slide_html()


def _combo(default, claims):
    cb = sensitivity.Combination(35.0, 15.0 if default else 40.0, 100.0, default=default)
    return sensitivity.CombinationResult(cb, claims=claims)


def test_robust_column():
    def c(cid, holds):
        return Claim(cid, "§x", "statement", measured="m", holds=holds, margin="+1 mm (x)")

    sens = sensitivity.SensitivityResult(
        widths_mm=(35.0,), alphas_per_s=(15.0, 40.0), quick=True, sequences=("aka",),
        combinations=[_combo(True, [c("same", True), c("flips", True), c("gone", False),
                                    c("never", None)]),
                      _combo(False, [c("same", True), c("flips", False), c("never", None)])])
    rows = {r["id"]: r for r in sens.verdict_table()}
    assert rows["same"]["robust"] is True
    assert rows["flips"]["robust"] is False
    assert rows["gone"]["robust"] is False and rows["gone"]["verdicts"] == ["fails",
                                                                            "not-measured"]
    assert rows["never"]["robust"] is None
    assert sens.robust_counts() == {"robust": 1, "not robust": 2, "never measured": 1}
    page = sens.verdict_html()
    assert page.count("<tr>") == 1 + 4  # header and one row per claim id


def test_unknown_claim_group_raises_before_running(monkeypatch):
    monkeypatch.setattr(importlib.import_module("tongue_ti.engine.simulate"), "simulate_batch",
                        _fake_batch([]))
    with pytest.raises(ValueError, match="unknown claim group"):
        sensitivity.mass_damping_sensitivity(groups=["fig99"])
