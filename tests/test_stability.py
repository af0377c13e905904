"""tongue_ti.studies.stability: the grid's axes, the shipped target's cell, the neighbourhood share and
the nearest reversals, the claims, the maps' figure and bad input (issue 17 items 2–3).

One simulation (the shipped [aka] at a 1 ms step, and the same run through the map); the rest
is synthetic tables."""
import math

import numpy as np
import pytest

from tongue_ti.studies import stability
from tongue_ti.model.control import load_targets, shifted_target
from tongue_ti.errors import InputError
from tongue_ti.model import TongueModel
from tongue_ti.model.muscles import MUSCLES
from tongue_ti.studies.stability import OUTSIDE, StabilityGrid, StabilityMap

G, T, IL = (MUSCLES.index(m) for m in ("GGp", "STY", "IL"))


@pytest.fixture(scope="module")
def rest():
    return TongueModel.default().muscles.rest_lambda_mm()


def test_grids_as_documented():
    full, quick = stability.full_grid(), stability.quick_grid()
    assert full.shape == (21, 21) and quick.shape == (5, 5)
    for g, half, step in ((full, 0.25, 0.025), (quick, 0.10, 0.05)):
        for axis in (g.balance, g.strength):
            assert axis[0] == pytest.approx(-half) and axis[-1] == pytest.approx(half)
            assert np.diff(axis) == pytest.approx(np.full(len(axis) - 1, step))
            assert 0.0 in axis  # the shipped target exactly on the grid
        assert g.index(0.0, 0.0) == (len(g.strength) // 2, len(g.balance) // 2)
    # the ±5 % neighbourhood: 5 x 5 points of the full grid, 3 x 3 of the quick one
    o = np.ones(full.shape, int)
    assert stability.neighbourhood_share(full, o)["points"] == 25
    assert stability.neighbourhood_share(quick, np.ones(quick.shape, int))["points"] == 9


def test_axes_change_the_documented_lambdas(rest):
    lam0 = load_targets()["k_back"]
    assert stability.recruited_muscles(lam0, rest) == ("GGp", "STY", "IL")
    b, s = 0.05, -0.025
    lam = stability.target_lambda_mm(b, s, lam0, rest)
    assert lam[G] == pytest.approx(lam0[G] + b * rest[G] - s * rest[G])
    assert lam[T] == pytest.approx(lam0[T] - b * rest[G] - s * rest[T])
    assert lam[IL] == pytest.approx(lam0[IL] - s * rest[IL])
    others = [k for k in range(len(MUSCLES)) if k not in (G, T, IL)]
    assert np.array_equal(lam[others], lam0[others])
    # balance alone is Figures 12-13's backward shift of b * rest λ_GGp mm per muscle
    assert stability.target_lambda_mm(b, 0.0, lam0, rest) == pytest.approx(
        shifted_target(lam0, b * rest[G], "backward"))
    # strength alone: each recruited λ moves by s of its rest λ
    d = stability.target_lambda_mm(0.0, 0.1, lam0, rest) - lam0
    assert d[[G, T, IL]] == pytest.approx(-0.1 * rest[[G, T, IL]])


def test_planned_runs_carry_the_grid_lambdas(rest):
    grid = StabilityGrid.centred(3, 0.02)  # inside the λ range around k_front (GGp 0.45 x rest)
    model = TongueModel.default()
    smap, runs = stability._plan("iki", grid, 1e-3, model)
    assert smap.target_name == "k_front" and len(smap.rows) == 9 and len(runs) == 9
    for k, _, kw in runs:
        row = smap.rows[k]
        assert kw["sequence"] == "iki" and kw["dt_s"] == 1e-3
        tgt = kw["targets"]["k_front"]
        want = stability.target_lambda_mm(row["balance"], row["strength"],
                                          load_targets()["k_front"], rest)
        got = np.array([tgt[m] for m in MUSCLES] if isinstance(tgt, dict) else tgt, float)
        assert got == pytest.approx(want, abs=1e-12)
        assert row["balance_shift_mm"] == pytest.approx(row["balance"] * rest[G])


def test_points_outside_the_lambda_range_are_kept_not_run():
    # around k_back (STY 0.60, GGp 0.55 x rest): b = 0.4 puts λ_STY at 0.60 - 0.4 r_GGp/r_STY
    # = 0.39 x rest, s = 0.2 λ_GGp at 0.35: outside 0.4-1.6, not run
    grid = StabilityGrid(balance=(0.0, 0.4), strength=(0.0, 0.2))
    smap, runs = stability._plan("aka", grid, 1e-3, TongueModel.default())
    assert [k for k, _, _ in runs] == [0]
    st = smap.status()
    assert st[0, 1] == OUTSIDE and st[1, 0] == OUTSIDE and st[1, 1] == OUTSIDE
    assert "STY" in smap.rows[1]["error"] and "outside the allowed range" in smap.rows[1]["error"]


def test_shipped_target_cell_equals_a_direct_simulate():
    from tongue_ti import simulate

    grid = StabilityGrid(balance=(0.0, 0.4), strength=(0.0, 0.2))  # one run, three not run
    smap = stability.stability_map("aka", grid, quick=True)
    assert smap.runs == 1 and smap.counts()[OUTSIDE] == 3
    row = smap.rows[0]
    ref = simulate("aka", dt_s=1e-3).summary_row()
    assert row["status"] in ("ok", "warning")
    for c in ("node3_forward_slide_mm", "node3_loop_area_mm2", "closure_onset_ms",
              "closure_release_ms", "node1_forward_slide_mm"):
        assert row[c] == pytest.approx(ref[c], abs=1e-6), c
    assert row["node3_loop"] == ref["node3_loop"]
    assert smap.orientation()[0, 0] == (1 if ref["node3_loop"] == "counter-clockwise" else -1)
    assert (smap.orientation()[[0, 1, 1], [1, 0, 1]] == 0).all()
    assert smap.extra["runs_all"] == 1 and smap.extra["runs_per_s"] > 0


def _synthetic_map(grid, orient, area=None, status=None, sequence="aka"):
    """A StabilityMap from an orientation array (+1 ccw, -1 cw, 0 failed)."""
    rows = []
    nb = len(grid.balance)
    for k, (b, s) in enumerate(grid.points()):
        o = int(orient[k // nb, k % nb])
        st = status[k // nb][k % nb] if status is not None else ("ok" if o else "failed")
        a = (3.0 if area is None else float(area[k // nb, k % nb])) * o
        row = {"sequence": sequence, "balance": b, "strength": s, "status": st,
               "error": "diverged" if st == "failed" else ""}
        if st in ("ok", "warning"):
            row.update(node3_loop="counter-clockwise" if o > 0 else "clockwise",
                       node3_loop_area_mm2=a, node3_forward_slide_mm=0.5 * o)
        rows.append(row)
    return StabilityMap(sequence=sequence, target_name="k_back", grid=grid, rows=rows,
                        base_lambda_mm=np.zeros(7), rest_lambda_mm=np.ones(7), dt_s=5e-4)


def test_neighbourhood_share_and_nearest_reversals_from_a_synthetic_table():
    grid = StabilityGrid.centred(9, 0.20)  # steps of 0.05: the neighbourhood is 3 x 3
    o = -np.ones(grid.shape, int)  # clockwise everywhere …
    o[4, 5] = 1        # … but b = +0.05, s = 0 (inside the neighbourhood)
    o[3, 3] = 0        # b = -0.05, s = -0.05 failed (inside)
    o[4, 1] = 1        # b = -0.15, s = 0 (the forward half-axis; b = -0.05, -0.10 keep it)
    o[7, 4] = 1        # s = +0.15, b = 0
    o[8, 8] = 1        # far corner, off both axes
    sh = stability.neighbourhood_share(grid, o)
    assert (sh["points"], sh["measured"], sh["kept"], sh["centre"]) == (9, 8, 7, -1)
    assert sh["share"] == pytest.approx(7 / 8)
    rev = stability.nearest_reversals(grid, o)
    assert rev["backward"] == pytest.approx(0.05)
    assert rev["forward"] == pytest.approx(0.15)
    assert rev["stronger"] == pytest.approx(0.15)
    assert rev["weaker"] is None and rev["weaker_searched"] == pytest.approx(0.20)
    assert rev["balance"] == pytest.approx(0.05) and rev["strength"] == pytest.approx(0.15)
    assert rev["anywhere"] == pytest.approx(0.05) and rev["anywhere_point"] == pytest.approx((0.05, 0.0))
    # an unmeasured point on a half-axis is skipped and counted
    o2 = o.copy()
    o2[4, 3] = 0
    assert stability.nearest_reversals(grid, o2)["forward_unmeasured"] == 1
    # points whose loop area lies in the edge band bound the share
    area = np.full(grid.shape, 3.0)
    area[5, 4] = 0.01  # b = 0, s = +0.05: kept, but within 0.05 mm²
    sh = stability.neighbourhood_share(grid, o, area)
    assert sh["uncertain"] == 1
    assert sh["share_low"] == pytest.approx(6 / 8) and sh["share_high"] == pytest.approx(7 / 8)


def test_claims_from_synthetic_maps_judge_the_share_with_its_margin():
    grid = StabilityGrid.centred(9, 0.20)
    keep = -np.ones(grid.shape, int)
    half = keep.copy()
    half[3:6, 3] = 1  # three of the nine neighbourhood points reverse: 6/9 = 67 %
    maps = {"aka": _synthetic_map(grid, keep), "uku": _synthetic_map(grid, half, sequence="uku"),
            "iki": _synthetic_map(grid, half, sequence="iki")}
    by_id = {c.id: c for c in stability.claims(maps)}
    assert by_id["stability_aka"].holds is True and "100.0 %" in by_id["stability_aka"].measured
    assert by_id["stability_aka"].margin.startswith("+10.00 %")
    assert "not the paper's orientation" in by_id["stability_aka"].measured
    assert by_id["stability_uku"].holds is False  # 67 % < 90 %
    assert by_id["stability_iki"].holds is True   # 67 % <= 75 %
    assert by_id["stability_iki"].margin.startswith("+8.33 %")
    # 9/9 kept: one reversal gives 8/9 < 90 %; 6/9 kept: one more kept gives 7/9 > 75 %
    assert "1 of the 9 points changing orientation" in by_id["stability_aka"].margin
    assert "1 of the 9 points changing orientation" in by_id["stability_iki"].margin
    assert "3 of the 9 points" in by_id["stability_uku"].margin  # 6/9 needs 3 more for 90 %
    assert "the paper's orientation" in by_id["stability_iki"].measured
    assert "forward: 5.0 %" in by_id["stability_iki"].measured
    assert not any(c.near_edge for c in by_id.values())
    # a verdict that edge-band points could flip is flagged near the edge
    area = np.full(grid.shape, 3.0)
    area[3:6, 5] = 0.02   # three kept points within the band: 3/9 .. 6/9 kept
    maps["iki"] = _synthetic_map(grid, half, area=area, sequence="iki")
    c = {c.id: c for c in stability.claims(maps)}["stability_iki"]
    assert c.holds is True and c.near_edge is False  # 33-67 %: all <= 75 %
    maps["uku"] = _synthetic_map(grid, keep, area=area, sequence="uku")
    c = {c.id: c for c in stability.claims(maps)}["stability_uku"]
    assert c.holds is True and c.near_edge is True   # 67-100 %: either side of 90 %
    # a missing map, or a failed shipped target, is not measured
    failed_centre = keep.copy()
    failed_centre[4, 4] = 0
    cl = stability.claims({"aka": _synthetic_map(grid, failed_centre)})
    assert [c.holds for c in cl] == [None, None, None]
    assert "failed" in cl[0].measured and "did not map" in cl[1].measured
    # the claims page gets the rows through paper.claims
    from tongue_ti import paper

    assert [c.id for c in paper.claims(groups=["stability"])] == [
        "stability_aka", "stability_uku", "stability_iki"]


def test_figure_draws_failed_and_outside_points(tmp_path):
    from tongue_ti.reports import figures

    grid = StabilityGrid.centred(5, 0.10)
    o = np.ones(grid.shape, int)
    o[0, 0] = 0
    status = [["ok"] * 5 for _ in range(5)]
    status[0][0] = "failed"
    status[4][4] = OUTSIDE
    status[4][3] = OUTSIDE
    m = _synthetic_map(grid, o, status=status)
    assert "node3_loop" not in m.rows[-1]  # outside: not run
    fig = figures.figure_stability_maps({"aka": m, "iki": _synthetic_map(grid, -o, sequence="iki")})
    fig.savefig(tmp_path / "maps.png", dpi=50)
    assert (tmp_path / "maps.png").stat().st_size > 10_000
    assert m.orientation()[4, 4] == 0 and m.orientation()[0, 0] == 0
    assert m.failures() == [(-0.1, -0.1, "diverged")]


@pytest.mark.parametrize("call, name", [
    (lambda: StabilityGrid.centred(0), "n="),
    (lambda: StabilityGrid.centred(3, float("nan")), "half_range"),
    (lambda: StabilityGrid.centred(3, 0.1, n_strength=2.5), "n_strength"),
    (lambda: StabilityGrid(balance=(0.0, math.nan), strength=(0.0,)), "balance[1]"),
    (lambda: StabilityGrid(balance=(0.1, 0.0), strength=(0.0,)), "increasing"),
    (lambda: StabilityGrid(balance=(), strength=(0.0,)), "balance"),
    (lambda: StabilityGrid(balance=(0.0,), strength=(1.5,)), "strength[0]"),
    (lambda: stability.stability_maps(("aka", "aqa")), "aqa"),
    (lambda: stability.stability_maps(()), "sequences"),
    (lambda: stability.stability_maps(("aka",), grid="21x21"), "grid"),
    (lambda: stability.stability_maps(("aka",), dt_s=float("nan")), "dt_s"),
    (lambda: stability.neighbourhood_share(StabilityGrid((0.1, 0.2), (0.0,)),
                                           np.ones((1, 2), int)), "shipped target"),
])
def test_bad_input_names_the_parameter(call, name):
    with pytest.raises((InputError, ValueError, TypeError)) as err:
        call()
    assert name in str(err.value)
