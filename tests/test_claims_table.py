"""tongue_ti.paper.claims_table: each of the paper's claims counted once, model checks apart,
direction and size as separate verdicts, fragile marks, and the README's headline from the same
counts (synthetic claims; no simulation)."""
import re
from pathlib import Path

from tongue_ti.paper.claims import Claim, claims_to_json, read_claims_dir
from tongue_ti.paper.claims_page import collect_claims
from tongue_ti.paper.claims_table import (README_MARKERS, claims_headline, group_claims,
                                          headline_text, mark_fragile, measures_to_json,
                                          robustness_to_json, update_readme)

PEN = "penetration and contact oscillation < 0.1 mm"
SLIDE = "the tongue slides forward, ≈ 5 mm, during closure for V1 = [a]"
MESH = "model check (not a claim of the paper): no element folds"


def _synthetic():
    return [
        # one claim checked in three runs (two reports): one row
        Claim("contact_penetration_aka", "§2.2.4", PEN, "0.003 mm", holds=True, report="fig06_aka"),
        Claim("contact_penetration_iki", "§2.2.4", PEN, "0.002 mm", holds=True, report="fig08_iki"),
        Claim("contact_penetration", "§2.2.4", PEN, "0.003 mm", holds=True, report="fig10"),
        # one claim with a direction and a size verdict: one row, direction holds, size fails
        Claim("slide_v1_a_direction", "§3.3.1.3", SLIDE, "+5.4 mm", holds=True,
              aspect="direction", claim="slide_v1_a", report="fig10"),
        Claim("slide_v1_a", "§3.3.1.3", SLIDE, "7.0 mm", holds=False, aspect="size",
              claim="slide_v1_a", report="fig10"),
        # checked in two runs that disagree: fails, split
        Claim("forces_aka", "§2.2.3", "forces 0.5–1.5 N", "1.0 N", holds=True, report="fig06_aka"),
        Claim("forces_uku", "§2.2.3", "forces 0.5–1.5 N", "3.0 N", holds=False, report="fig07_uku"),
        # not measured anywhere
        Claim("fig13", "§3.3.2, Fig 13", "a small forward shift reverses", "not measured: x"),
        # model checks, in several runs: one row, apart from the paper's claims
        Claim("mesh_aka", "model check", MESH, "+0.06", holds=True, report="fig06_aka"),
        Claim("mesh", "model check", MESH, "+0.06", holds=True, report="fig10"),
        # beyond the paper: apart too
        Claim("speakers_run", "beyond the paper: speakers", "every speaker runs", holds=True,
              report="speakers"),
    ]


def test_each_claim_is_counted_once_and_model_checks_apart():
    groups = group_claims(_synthetic())
    kinds = [g.kind for g in groups]
    assert kinds.count("paper") == 4 and kinds.count("model check") == 1
    assert kinds.count("beyond the paper") == 1
    by = {g.paper_statement: g for g in groups}
    pen = by[PEN]
    assert len(pen.rows) == 3 and pen.status == "holds"
    assert pen.reports == ["fig06_aka", "fig08_iki", "fig10"]
    slide = next(g for g in groups if g.key == "claim:slide_v1_a")
    assert slide.aspects == {"direction": "holds", "size": "fails"} and slide.status == "fails"
    forces = by["forces 0.5–1.5 N"]
    assert forces.status == "fails" and forces.split == "1 of 2 checks hold"
    counts = claims_headline(groups)
    p = counts["paper"]
    assert (p["total"], p["holds"], p["fails"], p["not-measured"]) == (4, 1, 2, 1)
    assert p["direction"]["holds"] == 1 and p["size"]["fails"] == 1
    assert counts["model check"]["total"] == 1 and counts["model check"]["holds"] == 1
    text = headline_text(counts)
    assert text.startswith("Of the paper's 4 claims") and "1 hold, 2 do not and 1 are not" in text
    assert "Model checks, not the paper's claims: 1 of 1 hold." in text


def test_rows_written_before_the_aspect_field_pair_up_by_id():
    # the claims files of earlier runs: slide_v1_a_direction and slide_v1_a, without aspect
    old = [Claim("slide_v1_a_direction", "§3.3.1.3", "slides forward for [a]", holds=True,
                 report="fig10"),
           Claim("slide_v1_a", "§3.3.1.3", "slide ≈ 5 mm for [a]", holds=True, report="fig10")]
    (g,) = group_claims(old)
    assert g.aspects == {"direction": "holds", "size": "holds"}
    assert "slides forward" in g.paper_statement and "≈ 5 mm" in g.paper_statement


def test_fragile_marks_come_from_a_study_that_changes_the_verdict(tmp_path):
    d = tmp_path / "claims"
    claims_to_json(_synthetic()[:5], d / "fig10.claims.json")
    robustness_to_json("sensitivity", "mass and damping", ["a", "b", "c"],
                       [{"id": "contact_penetration", "section": "§2.2.4",
                         "paper_statement": PEN, "verdicts": ["holds", "fails", "holds"]},
                        {"id": "slide_v1_a_direction", "section": "§3.3.1.3",
                         "paper_statement": SLIDE, "verdicts": ["holds"] * 3}],
                       d / "sensitivity.robustness.json")
    measures_to_json({"aka": {"forward_slide_mm": 5.43, "slide_path_length_mm": 8.35,
                              "signed_loop_area_mm2": -6.6}}, d / "fig10.measures.json")
    from tongue_ti.paper.claims_table import load_robustness

    groups = mark_fragile(group_claims(read_claims_dir(d)), load_robustness(d))
    pen = next(g for g in groups if g.paper_statement == PEN)
    assert pen.fragile and "holds in 2 of 3 mass and damping points" in pen.fragile[0]
    assert not next(g for g in groups if g.key == "claim:slide_v1_a").fragile
    page = collect_claims(d, tmp_path / "claims.html").read_text(encoding="utf-8")
    assert page.count('data-status="') == 2  # two claims, each one row
    assert 'class="fragile"' in page and "+5.43" in page and "≈ +5" in page
    assert '<a href="fig10.html">fig10</a>' in page
    assert "forward_slide_mm" in page and "slide_path_length_mm" in page


def test_the_readme_headline_is_the_claims_pages(tmp_path):
    readme = tmp_path / "README.md"
    a, b = README_MARKERS
    readme.write_text(f"intro\n{a}\nold\n{b}\nrest\n", encoding="utf-8")
    text = headline_text(claims_headline(group_claims(_synthetic())))
    assert update_readme(readme, text) is True
    assert readme.read_text(encoding="utf-8") == f"intro\n{a}\n{text}\n{b}\nrest\n"
    assert update_readme(readme, text) is False  # already says it


def test_the_repository_readme_says_what_the_claims_files_count():
    # make report writes the README's headline from reports/claims; the two agree
    root = Path(__file__).resolve().parents[1]
    d = root / "reports" / "claims"
    if not any(d.glob("*.claims.json")):
        import pytest

        pytest.skip("no claims files in reports/claims")
    from tongue_ti.paper.claims_table import load_robustness

    groups = mark_fragile(group_claims(read_claims_dir(d)), load_robustness(d))
    want = headline_text(claims_headline(groups))
    a, b = README_MARKERS
    doc = (root / "README.md").read_text(encoding="utf-8")
    m = re.search(re.escape(a) + r"\n(.*?)\n" + re.escape(b), doc, re.S)
    assert m, "README.md has no claims-headline markers"
    assert m.group(1) == want
