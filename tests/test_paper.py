"""tongue_ti.paper: the pure measures on fabricated SimulationResults (no simulation runs)."""
from dataclasses import replace

import numpy as np
import pytest
from matplotlib.figure import Figure

from tongue_ti import paper
from tongue_ti.paper import judges_mechanics, judges_verdicts

from tongue_ti.reports import figures
from tongue_ti.paper.claims import Claim
from tongue_ti.model import TongueModel
from tongue_ti.model.muscles import MUSCLES
from tongue_ti.engine.results import SimulationResult

T = 461  # records of a Table I run at 1 ms


def fabricated(paths, *, closure=None, sequence="aka", palate=True, penetration=0.02):
    """A SimulationResult at rest except the four tracked nodes, which follow ``paths``
    (T, 4, 2) (or (T, 2) for all four, offset); ``closure`` (i0, i1) record indices of contact."""
    model = TongueModel.default()
    nodes = np.repeat(model.mesh.nodes[None], T, axis=0).copy()
    paths = np.asarray(paths, float)
    if paths.ndim == 2:
        paths = np.stack([paths + [-8.0 * j, 0.0] for j in range(4)], axis=1)
    nodes[:, list(model.tracked_nodes)] = paths
    pen = np.zeros((T, model.mesh.n_nodes))
    if closure is not None:
        pen[closure[0]: closure[1] + 1, model.tracked_nodes[2]] = penetration
    forces = np.zeros((T, 7))
    return SimulationResult(
        time_s=np.arange(T) * 1e-3, nodes_mm=nodes, muscle_force_n=forces,
        contact_force_n=np.zeros_like(pen), penetration_mm=pen,
        youngs_modulus_pa=np.full((T, model.mesh.n_elements), 12250.0),
        lambda_mm=np.zeros((T, 7)), tracked_nodes=model.tracked_nodes, dt_s=1e-3,
        sequence=sequence, palate=palate, config={}, stats={})


def loop_path(direction="ccw", x0=90.0, y0=100.0, r=3.0):
    """A closed loop over the run: counter-clockwise = up at the back, forward along the top."""
    th = np.linspace(0, 2 * np.pi, T)
    sgn = 1.0 if direction == "ccw" else -1.0
    return np.stack([x0 + r * np.cos(th), y0 + sgn * r * np.sin(th)], axis=1)


# ---------------------------------------------------------------------------------------------
def test_detect_reversal():
    assert paper.detect_reversal([1.0, 0.5, -0.2, -1.0]) == 2
    assert paper.detect_reversal([-1.0, -0.5, 0.3]) == 2
    assert paper.detect_reversal([1.0, 0.5, 0.1]) is None
    assert paper.detect_reversal([np.nan, -1.0]) is None
    assert paper.detect_reversal([0.0, -1.0]) is None
    assert paper.detect_reversal([1.0, np.nan, -0.5]) == 2  # a failed run is skipped
    assert paper.detect_reversal([1.0, -0.01, -0.5], tol_mm=0.05) == 2
    assert paper.detect_reversal([np.nan, -1.0, 1.0], baseline_sign=1) == 1


def test_shifted_target_and_range():
    lam = np.arange(1.0, 8.0) * 10
    b = paper.shifted_target(lam, 2.0, "backward")
    d = b - lam
    assert d[MUSCLES.index("STY")] == -2.0 and d[MUSCLES.index("GGp")] == 2.0
    assert np.count_nonzero(d) == 2
    f = paper.shifted_target(lam, 2.0, "forward") - lam
    assert np.allclose(f, -d)
    with pytest.raises(ValueError):
        paper.shifted_target(lam, 1.0, "sideways")
    rest = np.full(7, 50.0)
    lam = np.full(7, 50.0)
    # backward: STY down to 0.42*50 = 21 (room 29), GGp up to 1.58*50 = 79 (room 29)
    assert paper.max_shift_mm(lam, rest, "backward") == pytest.approx(29.0)
    lam[MUSCLES.index("STY")] = 25.0
    assert paper.max_shift_mm(lam, rest, "backward") == pytest.approx(4.0)


def test_horizontal_direction_closure_and_fallback():
    p = np.zeros((T, 2))
    p[:, 0] = 100.0 - np.linspace(0, 4, T)  # steadily forward (−x)
    p[:, 1] = 100.0
    r = fabricated(p, closure=(200, 300))
    f, basis = paper.horizontal_direction_mm(r)
    assert basis == "closure" and f == pytest.approx(4 * 100 / (T - 1), rel=1e-6)
    r0 = fabricated(p)  # no contact: the [k] hold of Table I (180–280 ms)
    f0, basis0 = paper.horizontal_direction_mm(r0)
    assert basis0 == "k_hold" and f0 == pytest.approx(4 * 100 / (T - 1), rel=1e-6)
    assert np.isnan(paper.horizontal_direction_mm(r0, fallback=False)[0])
    i0, i1 = paper.closing_phase_index(r)
    assert i0 == 150 and i1 == 200
    assert paper.closing_phase_index(r0) == (150, 180)


def test_palate_crossings_and_figure14_instants():
    g = np.array([2.0, 1.0, 0.0, -1.0, -0.5, 0.5, 1.0, np.nan, -1.0])
    up, down = paper.palate_crossings(g)
    assert up.tolist() == [2] and down.tolist() == [5]
    # a flat palate at y = 110 and node 3 rising through it at record 100, node 2 at 120,
    # node 3 coming down again at record 300
    palate = np.array([[0.0, 110.0], [200.0, 110.0]])
    t = np.arange(T)
    y3 = np.where(t < 100, 105 + 0.05 * t, np.where(t < 300, 110.5, 105.0))
    y3[100] = 110.0
    y2 = np.where(t < 120, 105.0, 111.0)
    paths = np.zeros((T, 4, 2))
    paths[..., 0] = [70.0, 80.0, 90.0, 100.0]
    paths[:, :, 1] = 100.0
    paths[:, 2, 1] = y3
    paths[:, 1, 1] = y2
    r = fabricated(paths, palate=False)
    inst = paper.figure14_instants(r, palate)
    assert inst == {"node3_up": 100, "node2_up": 120, "node3_down": 299}
    r_low = fabricated(np.stack([paths[:, :, 0], np.full((T, 4), 100.0)], axis=2), palate=False)
    assert paper.figure14_instants(r_low, palate) == {"node3_up": None, "node2_up": None,
                                                      "node3_down": None}


def test_palate_gap_series_uses_model_palate():
    model = TongueModel.default()
    pal = model.vocal_tract.palate
    x = 0.5 * (pal[10, 0] + pal[11, 0])
    path = np.array([[x, 0.0], [x, 500.0]])
    g = paper.palate_gap_series_mm(path, pal)
    assert g[0] > 0 > g[1]


def test_claims_without_closure_are_not_measured():
    r = fabricated(loop_path("ccw"))
    runs = {s: replace(r, sequence=s) for s in paper.SEQUENCES}
    cl = paper.claims(runs, groups=["vcv_loops", "ika", "slide_by_v1", "release", "contact",
                                    "fig11"])
    by_id = {c.id: c for c in cl}
    for cid in ("fig8_iki_backward", "fig9_ika_backward_2mm", "slide_v1_a", "slide_v1_u",
                "slide_v1_i", "slide_v1_a_direction", "slide_v1_u_direction",
                "slide_v1_i_direction", "slide_order_a_u_i", "release_forward",
                "contact_penetration", "fig11_distance_vs_slide"):
        assert by_id[cid].holds is None, cid
        assert by_id[cid].measured, cid
    # loops are measured without contact: the fabricated loops are counter-clockwise
    assert by_id["fig6_7_forward_loops"].holds is True


def test_claims_cover_every_design_row_when_nothing_ran():
    cl = paper.claims()
    assert all(isinstance(c, Claim) and c.holds is None and c.measured for c in cl)
    sections = " ".join(c.section for c in cl)
    for sec in ("§3.2.1", "§3.2.2", "§3.3.1.3", "§3.3.1.2", "Fig 12", "Fig 13", "§3.4", "§2.2.4",
                "§2.2.3", "Fig 3"):
        assert sec in sections, sec
    ids = [c.id for c in cl]
    assert len(ids) == len(set(ids))
    with pytest.raises(ValueError):
        paper.claims(groups=["nope"])
    assert all(c.id.endswith("_x") for c in paper.claims(groups=["contact"], suffix="x"))


def test_claims_measured_on_fabricated_runs():
    fwd = fabricated(loop_path("ccw", r=4.0), closure=(200, 300))
    small = fabricated(loop_path("ccw", r=2.0), closure=(200, 300))
    p = np.zeros((T, 2))
    p[:, 0] = 90.0 + np.linspace(0, 3, T)  # backward throughout
    p[:, 1] = 100.0 + np.sin(np.linspace(0, np.pi, T))
    back = fabricated(p, closure=(200, 300), sequence="iki")
    runs = {"aka": fwd, "uku": small, "iki": back}
    by_id = {c.id: c for c in paper.claims(runs, groups=["vcv_loops", "release", "contact"])}
    assert by_id["fig6_7_forward_loops"].holds is True
    assert by_id["fig6_7_a_larger_than_u"].holds is True
    assert by_id["fig8_iki_backward"].holds is True
    assert by_id["contact_penetration"].holds is True  # 0.02 mm, constant
    assert by_id["release_forward"].holds is False  # iki keeps moving backward
    deep = fabricated(loop_path("ccw"), closure=(200, 300), penetration=0.3)
    c = paper.claims({"aka": deep}, groups=["contact"])[0]
    assert c.holds is False and "0.300" in c.measured


def test_forward_slides_by_v1():
    p = np.zeros((T, 2))
    p[:, 0] = 100.0 - np.linspace(0, 4.6, T)
    p[:, 1] = 100.0
    a = fabricated(p, closure=(0, 100))  # node 3 moves 1 mm
    b = fabricated(p, closure=(0, 200))  # 2 mm
    n = fabricated(p)
    amp = paper.forward_slides_mm({"aka": a, "aki": b, "iki": n})
    assert amp["aka"] == pytest.approx(1.0) and amp["aki"] == pytest.approx(2.0)
    assert np.isnan(amp["iki"])
    by = paper.forward_slide_by_v1_mm({"aka": a, "aki": b, "iki": n})
    assert by["a"] == pytest.approx(1.5) and np.isnan(by["i"]) and "u" not in by


def test_slide_direction_and_size_are_judged_apart():
    # node 3 slides 1 mm per 100 records: V1 = [a] 5 mm forward, [u] 3 mm forward; [i] 2 mm
    # FORWARD -- the right size in the wrong direction: its direction fails, its size holds
    def run(seq, mm, sign):
        p = np.zeros((T, 2))
        p[:, 0] = 100.0 - sign * np.linspace(0, 4.6, T)
        p[:, 1] = 100.0
        return fabricated(p, closure=(0, int(round(100 * mm))), sequence=seq)

    size = {"a": 5.0, "u": 3.0, "i": 2.0}
    runs = {s: run(s, size[s[0]], +1) for s in paper.SEQUENCES}
    by_id = {c.id: c for c in paper.claims(runs, groups=["slide_by_v1"])}
    assert by_id["slide_v1_a_direction"].holds and by_id["slide_v1_u_direction"].holds
    assert by_id["slide_v1_i_direction"].holds is False
    assert all(by_id[f"slide_v1_{v}"].holds for v in "aui")
    assert by_id["slide_order_a_u_i"].holds is True
    # the same [i] sliding backward: its direction holds too, the sizes do not change
    runs.update({s: run(s, 2.0, -1) for s in paper.SEQUENCES if s[0] == "i"})
    by_id = {c.id: c for c in paper.claims(runs, groups=["slide_by_v1"])}
    assert by_id["slide_v1_i_direction"].holds is True and by_id["slide_v1_i"].holds


def test_constriction_x_and_muscle_actions_on_shapes():
    model = TongueModel.default()
    X = model.mesh.nodes.copy()
    d = model.mesh.dorsal_nodes
    X[d[7], 1] += 40.0  # one dorsal node pushed far beyond the palate
    assert paper.constriction_x_mm(X, model) == pytest.approx(X[d[7], 0])

    rest = model.muscles.rest_lambda_mm()

    class Eq:
        def __init__(self, nodes, muscle, fraction=0.85):
            self.nodes_mm = nodes
            self.lambda_mm = rest * 1.1
            self.lambda_mm[MUSCLES.index(muscle)] = rest[MUSCLES.index(muscle)] * fraction
    shift = model.mesh.nodes.copy()
    free = np.setdiff1d(np.arange(model.mesh.n_nodes), model.mesh.fixed_nodes)
    shift[free] += [-2.0, 1.0]  # forward and up: GGp's action
    eqs = {"GGp": Eq(shift, "GGp"), "HG": Eq(shift, "HG"), "STY": Eq(shift, "STY", 0.88),
           "SL": RuntimeError("x")}
    acts = paper.muscle_actions(eqs, model)
    assert acts["GGp"]["holds"] is True and acts["HG"]["holds"] is False
    assert acts["SL"]["holds"] is None and acts["VERT"]["holds"] is None
    assert acts["GGp"]["fraction"] == pytest.approx(0.85) and acts["STY"]["fraction"] == pytest.approx(0.88)
    cl = {c.id: c for c in paper.claims(muscle_actions_=acts, groups=["fig3"])}
    assert cl["fig3_GGp"].holds is True and cl["fig3_HG"].holds is False
    assert cl["fig3_SL"].holds is None
    # a muscle settled at a weaker command than the others says so
    assert "at λ = 0.88 × rest; at the others' 0.85 its settle failed" in cl["fig3_STY"].measured
    assert "×" not in cl["fig3_GGp"].measured


def test_figures_on_fabricated_results(tmp_path):
    runs = {s: replace(fabricated(loop_path("ccw" if s[0] != "i" else "cw"),
                                  closure=(200, 300)), sequence=s) for s in paper.SEQUENCES}
    fig = figures.figure10_node3_all_sequences(runs)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    model = TongueModel.default()
    cmp = paper.PalateComparison(
        sequence="aka", with_palate=runs["aka"], without_palate=replace(runs["aka"], palate=False),
        instants={"node3_up": 210, "node2_up": None, "node3_down": 290},
        target_nodes=model.mesh.nodes, first_contact_index=200, max_gap_before_mm=0.0,
        max_gap_after_mm=1.0, target_distance_mm=0.5, loop_area_mm2=(1.0, 2.0))
    assert isinstance(figures.figure14_no_palate(cmp), Figure)
    assert cmp.instant_times_ms()["node2_up"] is None
    html = figures.sequence_animation_html(runs["aka"], max_frames=4)
    assert "<script" in html and "animation" in html.lower()
    out = figures.animate_sequence(runs["aka"], tmp_path / "a.html", max_frames=3)
    assert out.stat().st_size > 1000
    with pytest.raises(ValueError):
        figures.animate_sequence(runs["aka"], tmp_path / "a.mp3")
    assert isinstance(figures.figure_timing(), Figure)


def test_moduli_claim_judges_the_muscles_at_speech_forces():
    # §2.2.3: 40–75 kPa *at* 0.5–1.5 N; a muscle peaking below 0.5 N is listed, not judged
    model = TongueModel.default()
    path = np.repeat(model.mesh.nodes[list(model.tracked_nodes)][None], T, axis=0)

    def run(forces_n, moduli_pa):
        r = fabricated(path)
        r.muscle_force_n[200] = 0.0
        E = r.youngs_modulus_pa
        for m, f in forces_n.items():
            r.muscle_force_n[200, MUSCLES.index(m)] = f
            E[200, np.asarray(model.muscles.elements[m], int)] = moduli_pa[m]
        return r

    def moduli_claim(r):
        return {c.id: c for c in judges_mechanics.claims_forces({"aka": r}, model)}["moduli_main_muscles"]

    forces = {"GGa": 0.1, "HG": 0.2, "GGp": 1.0, "STY": 0.7}  # shared elements: the last wins
    ok = run(forces, {"GGp": 57e3, "STY": 56e3, "GGa": 30e3, "HG": 45e3})
    c = moduli_claim(ok)
    assert c.holds is True and "(at 0.10 N, not judged)" in c.measured
    assert moduli_claim(run(forces, {"GGp": 32e3, "STY": 56e3, "GGa": 30e3, "HG": 45e3})).holds is False
    weak = {m: 0.1 for m in forces}
    assert moduli_claim(run(weak, {m: 30e3 for m in forces})).holds is None


def _margin_value(claim):
    return float(claim.margin.split()[0])


def test_margin_rule():
    # holds: the smallest distance; near the edge when any distance is within the band
    m = judges_verdicts.margin_of([("a", 0.5, "mm"), ("b", 0.004, "mm")])
    assert m["margin"].startswith("+0.004 mm (b)") and m["near_edge"] is True
    assert judges_verdicts.margin_of([("a", 0.5, "mm"), ("b", 0.3, "mm²")])["near_edge"] is False
    # fails: the worst broken condition; near the edge only if every broken one is within it
    m = judges_verdicts.margin_of([("a", -0.004, "mm"), ("b", 2.0, "mm")])
    assert m["margin"].startswith("-0.004 mm (a)") and m["near_edge"] is True
    m = judges_verdicts.margin_of([("a", -0.004, "mm"), ("b", -0.3, "mm")])
    assert m["margin"].startswith("-0.30 mm (b)") and m["near_edge"] is False
    # the closest condition is chosen relative to its unit's band (0.04 mm² < 0.05, 0.02 mm > 0.01)
    assert "(area)" in judges_verdicts.margin_of([("slide", 0.02, "mm"), ("area", 0.04, "mm²")])["margin"]
    assert judges_verdicts.margin_of([("x", float("nan"), "mm")]) == {}


def test_every_judged_claim_has_a_margin_of_its_verdicts_sign():
    fwd = fabricated(loop_path("ccw", r=4.0), closure=(200, 300))
    small = fabricated(loop_path("ccw", r=2.0), closure=(200, 300))
    p = np.zeros((T, 2))
    p[:, 0] = 90.0 + np.linspace(0, 3, T)
    p[:, 1] = 100.0 + np.sin(np.linspace(0, np.pi, T))
    back = fabricated(p, closure=(200, 300), sequence="iki")
    deep = fabricated(loop_path("ccw"), closure=(200, 300), penetration=0.3)
    judged = 0
    for runs in ({"aka": fwd, "uku": small, "iki": back}, {"aka": deep}):
        for c in paper.claims(runs, groups=["vcv_loops", "release", "contact", "mesh"]):
            if c.holds is None:
                continue
            judged += 1
            assert c.margin, c.id
            assert (_margin_value(c) > 0) == c.holds, (c.id, c.margin)
    assert judged >= 6
    # a loop whose smallest area is a hair above zero is flagged
    tiny = fabricated(loop_path("ccw", r=0.05), closure=(200, 300))
    c = {c.id: c for c in paper.claims({"aka": fwd, "uku": tiny, "iki": back},
                                       groups=["vcv_loops"])}["fig6_7_forward_loops"]
    assert c.holds is True and c.near_edge is True and "uku" in c.margin


def test_claims_page_shows_margin_and_edge(tmp_path):
    from tongue_ti.paper.claims import claims_from_json, claims_to_json, format_claim
    from tongue_ti.paper.claims_page import render_claims_html

    cl = [Claim("a", "§1", "x", "1 mm", "> 0", True, margin="+1.00 mm (x)"),
          Claim("b", "§2", "y", "0.001 mm", "> 0", True, margin="+0.001 mm (y)", near_edge=True)]
    back = claims_from_json(claims_to_json(cl, tmp_path / "c.claims.json"))
    assert back == cl
    text = render_claims_html(back, tmp_path / "c.html").read_text()
    assert "+0.001 mm (y)" in text and text.count('class="edge" title') == 1
    assert "1 near the edge" in text
    assert "NEAR THE EDGE" in format_claim(cl[1]) and "NEAR" not in format_claim(cl[0])


def test_figure3_vote_over_commands():
    # IL's sign test ("depresses the tip": tip_dy < -0.2 mm) on fabricated postures: the verdict
    # is the majority of the commands that settled, a split vote is near the edge, a tie is
    # not measured
    from types import SimpleNamespace

    from tongue_ti.engine.simulate import SimulationDiverged

    model = TongueModel.default()
    rest_lam = model.muscles.rest_lambda_mm()
    tip = model.mesh.column_nodes(model.mesh.n_columns - 1)

    def posture(tip_dy, f=0.85):
        X = np.array(model.mesh.nodes)
        X[tip, 1] += tip_dy
        lam = np.array(rest_lam)
        lam[MUSCLES.index("IL")] *= f
        return SimpleNamespace(nodes_mm=X, lambda_mm=lam)

    def claim(votes, shown=-0.5):
        acts = paper.muscle_actions({"IL": posture(shown)}, model, votes={"IL": votes})
        return {c.id: c for c in paper.claims(muscle_actions_=acts, groups=["fig3"])}["fig3_IL"]

    c = claim({0.85: posture(-0.5), 0.88: posture(-0.4), 0.91: posture(-0.3)})
    assert c.holds is True and not c.near_edge and c.margin.startswith("+0.20 mm")
    c = claim({0.85: posture(+0.03), 0.88: posture(-0.41), 0.91: posture(-0.26)}, shown=+0.03)
    assert c.holds is True and c.near_edge and "disagree" in c.margin
    assert "0.85: fails, 0.88: holds, 0.91: holds" in c.measured
    c = claim({0.85: SimulationDiverged("x"), 0.88: posture(-0.41), 0.91: posture(+0.1)})
    assert c.holds is None and "no settle" in c.measured
    c = claim({0.85: SimulationDiverged("x"), 0.88: posture(-0.41), 0.91: posture(-0.26)})
    assert c.holds is True and c.near_edge  # a command that did not settle is not unanimous


def _palate_comparison(node3_up):
    runs = fabricated(loop_path("ccw"), closure=(200, 300))
    return paper.PalateComparison(
        sequence="aka", with_palate=runs, without_palate=replace(runs, palate=False),
        instants={"node3_up": node3_up, "node2_up": None, "node3_down": None},
        target_nodes=TongueModel.default().mesh.nodes, first_contact_index=200,
        max_gap_before_mm=0.0, max_gap_after_mm=1.06, target_distance_mm=0.004,
        loop_area_mm2=(2.0, 0.9))


@pytest.mark.parametrize("node3_up", [None, 210])
def test_fig14_rows_are_judged_by_what_they_state(node3_up):
    # the rows used to say "not measured" while giving the measured RMS distance, both in the
    # same words; each row is now judged by its own measure, the crossing only adds context
    cl = paper.claims(palate=_palate_comparison(node3_up), groups=["fig14"])
    by = {c.id: c for c in cl}
    reached, separate = by["fig14_target_reached"], by["fig14_paths_separate"]
    assert reached.holds is True and "RMS dorsal distance" in reached.measured
    assert "0.00 mm" in reached.measured and reached.tolerance == "< 1 mm"
    assert separate.holds is False and "loop area without palate +0.9 mm²" in separate.measured
    assert reached.measured != separate.measured
    assert ("never passes the palate line" in reached.measured) == (node3_up is None)
    for c in cl:  # a status always agrees with its text
        assert (c.holds is None) == c.measured.startswith("not measured"), c


def test_animation_html_loads_nothing_from_the_network():
    import re

    html = figures.sequence_animation_html(fabricated(loop_path("ccw"), closure=(200, 300)),
                                           max_frames=3)
    assert not re.search(r"(href|src)=[\"']?https?://", html), "a network asset"
    assert "font-awesome" not in html and 'class="fa' not in html
    buttons = re.findall(r"<button[^>]*>(.*?)</button>", html, re.S)
    assert len(buttons) == 9 and all(re.sub(r"<[^>]+>", "", b).strip() for b in buttons)


def test_a_reversal_search_away_from_the_papers_direction_is_judged_so():
    # the model's [aka] already moves backward: the search shifted forward (the direction that
    # can reverse it), so the paper's "only a large backward shift reverses the loop" fails,
    # and says why
    lam = np.full(7, 50.0)
    rev = paper.ReversalSearch(
        sequence="aka", direction="forward", target_name="k_back",
        shifts_mm=np.array([0.0, 1.0, 2.0]), forward_mm=np.array([-1.5, -0.5, 0.7]),
        basis=["closure"] * 3, original_lambda_mm=lam, boundary_index=2, boundary_shift_mm=2.0,
        boundary_lambda_mm=lam + 2.0, constriction_x_mm=90.0, boundary_constriction_x_mm=88.0,
        constriction_shift_mm=-2.0, pns_x_mm=93.0, results=[None] * 3)
    (c,) = paper.claims(reversal_aka=rev, groups=["fig12"])
    assert c.holds is False
    assert "already moves backward" in c.measured and "forward shift of 2.00 mm" in c.measured
