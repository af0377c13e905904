"""SPEECHart's utterance plans and results as data, and a plan run from rest (issue 29 item 2).

The reference results (``../shared/speechart/reference/*_demo_ai.npz``, SPEECHart's shipped
'ai' demo) are read from beside the repository and never copied in; the tests that need them
skip without the folder.  Round trips write their files to ``tmp_path``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tongue_ti.errors import InputError, UnknownNameError
from tongue_ti.model.muscles import MUSCLES
from tongue_ti.model.speechart import (PROJECT_MUSCLE, SPEECHART_MUSCLES, UtterancePlan,
                                       read_speechart, read_utterance)
from tongue_ti.studies.speechart_runs import compare_nodes, plan_schedule, simulate_plan

SPEAKER_DIR = Path(__file__).resolve().parents[2] / "shared" / "speechart"
needs_speechart = pytest.mark.skipif(not (SPEAKER_DIR / "reference").is_dir(),
                                     reason=f"no SPEECHart reference results in {SPEAKER_DIR}")


def _plan():
    return UtterancePlan([0.05, 0.03], [0.25, 0.1], {"GGP": [4.5, -20.0], "STY": [9.0, -37.0]},
                         jaw_rotation_deg=[1.0, -1.0], hyoid_mm=[0.5, 0.0], targets="ak")


# -- the plan ------------------------------------------------------------------------------------
def test_plan_defaults_knots_and_checks():
    p = _plan()
    assert p.n_targets == 2 and p.targets == "ak"
    assert p.delta_lambda_mm["GGA"] == (0.0, 0.0) and set(p.delta_lambda_mm) == set(SPEECHART_MUSCLES)
    assert p.lip_protrusion_mm == (0.0, 0.0)
    assert p.duration_s == pytest.approx(0.43)
    np.testing.assert_allclose(p.knot_times_s(), [0, 0.05, 0.30, 0.33, 0.43])
    k = p.delta_lambda_knots()
    assert k.shape == (5, 7)
    np.testing.assert_array_equal(k[:, SPEECHART_MUSCLES.index("GGP")], [0, 4.5, 4.5, -20, -20])
    assert set(p.moves_articulators()) == {"jaw_rotation_deg", "hyoid_mm"}
    assert p.with_articulators_still().moves_articulators() == {}
    with pytest.raises(UnknownNameError, match="GGp"):
        UtterancePlan([0.05], [0.1], {"GGp": [1.0]})
    with pytest.raises(InputError, match="2 numbers"):
        UtterancePlan([0.05, 0.05], [0.1], {})
    with pytest.raises(InputError, match="> 0"):
        UtterancePlan([0.0], [0.1], {})
    with pytest.raises(InputError, match="non-finite"):
        UtterancePlan([0.05], [0.1], {"IL": [np.nan]})


def test_plan_round_trip_through_fields_npz_and_mat(tmp_path):
    p = _plan()
    assert UtterancePlan.from_fields(p.to_fields(), targets="ak") == p
    t = np.linspace(0.0, p.duration_s, 7)
    nodes = np.arange(7 * 221 * 2, dtype=float).reshape(7, 221, 2)
    fields = {**p.to_fields(), "timeOfFrames": t, "tongue": nodes.reshape(7, 442),
              "targetString": "rak", "modelName": "xx"}
    np.savez(tmp_path / "u.npz", **fields)
    pytest.importorskip("scipy")
    from scipy.io import savemat

    savemat(tmp_path / "u.mat", fields)
    for name in ("u.npz", "u.mat"):
        u = read_utterance(tmp_path / name)
        assert u.plan == p and u.model_name == "xx"
        np.testing.assert_array_equal(u.time_s, t)
        np.testing.assert_array_equal(u.nodes_mm, nodes)  # x0, y0, x1, ... = node k's (x, y)
    with pytest.raises(InputError, match="suffix"):
        read_utterance(tmp_path / "u.txt")
    np.savez(tmp_path / "bad.npz", **{k: v for k, v in fields.items() if k != "tongue"})
    with pytest.raises(InputError, match="tongue"):
        read_utterance(tmp_path / "bad.npz")


# -- SPEECHart's shipped results -------------------------------------------------------------
@needs_speechart
@pytest.mark.parametrize("spk", ["m1", "cs"])
def test_reference_ai_result_reads(spk):
    u = read_utterance(SPEAKER_DIR / "reference" / f"{spk}_demo_ai.npz")
    assert u.model_name == spk and u.time_s.shape == (50,) and u.nodes_mm.shape == (50, 221, 2)
    assert u.time_s[0] == 0.0 and np.all(np.diff(u.time_s) > 0)
    assert 0.25 < u.time_s[-1] <= u.plan.duration_s == pytest.approx(0.26)
    p = u.plan
    assert p.targets == "ai" and p.dur_transition_s == (0.05, 0.05) and p.dur_hold_s == (0.08, 0.08)
    assert p.delta_lambda_mm["GGP"] == (20, -15) and p.delta_lambda_mm["GGA"] == (-10, 20)
    assert p.delta_lambda_mm["STY"] == (0, -15) and p.delta_lambda_mm["HYO"] == (0, 0)
    assert p.jaw_rotation_deg == (9, -10) and p.lip_protrusion_mm == (2, -6)
    assert p.hyoid_mm == (4, -4) and p.lip_rotation_deg == (0, 0)
    # frame 0 is the speaker's rest mesh in this project's node order
    np.testing.assert_array_equal(u.nodes_mm[0], read_speechart(SPEAKER_DIR / f"{spk}_model.xml").mesh.nodes)
    # the lambda fields are stored under shifted names: STY's is the one that drops by 15 mm
    lam = u.lambda_mm
    assert lam["STY"][-1] - lam["STY"][1] == pytest.approx(-15.0)
    assert lam["HYO"][-1] == pytest.approx(lam["HYO"][1])
    assert lam["GGP"][-1] - lam["GGP"][10] == pytest.approx(-35.0)


# -- running a plan --------------------------------------------------------------------------
def test_plan_schedule_maps_the_muscles():
    rest = np.arange(1.0, 8.0) * 10
    p = UtterancePlan([0.01], [0.0], {m: [float(i + 1)] for i, m in enumerate(SPEECHART_MUSCLES)})
    t, lam = plan_schedule(p, rest)
    np.testing.assert_allclose(t, [0, 0.01, 0.01])
    np.testing.assert_array_equal(lam[0], rest)
    for i, m in enumerate(SPEECHART_MUSCLES):
        assert lam[1, MUSCLES.index(PROJECT_MUSCLE[m])] == rest[MUSCLES.index(PROJECT_MUSCLE[m])] + i + 1
    assert [PROJECT_MUSCLE[m] for m in SPEECHART_MUSCLES] == ["GGp", "GGa", "HG", "STY", "VERT", "SL", "IL"]
    with pytest.raises(ValueError, match="> 0"):
        plan_schedule(UtterancePlan([0.01], [0.0], {"VER": [-80.0]}), rest)


def test_compare_nodes_interpolates_in_time():
    t = np.array([0.0, 1.0])
    x = np.zeros((2, 3, 2))
    x[1, :, 0] = 2.0  # every node moves 2 mm in x over 1 s
    ref = np.zeros((2, 3, 2))
    c = compare_nodes(t, x, np.array([0.5, 2.0]), ref)  # the frame after the run is left out
    assert c["frames"] == 1 and c["rms_mm"] == pytest.approx(1.0) and c["worst_mm"] == pytest.approx(1.0)


def test_simulate_plan_refuses_what_is_not_built():
    with pytest.raises(NotImplementedError, match="item 3"):
        simulate_plan("m1_model.xml", _plan())
    with pytest.raises(NotImplementedError, match="item 1"):
        simulate_plan("m1_model.xml", _plan(), equivalent=False)


@needs_speechart
def test_simulate_plan_runs_from_rest_on_the_speaker_time_axis():
    spk = SPEAKER_DIR / "m1_model.xml"
    p = UtterancePlan([0.01], [0.01], {"GGA": [-10.0], "STY": [-5.0]},
                      lip_protrusion_mm=[2.0], targets="a")  # the lips move no tongue node
    r = simulate_plan(spk, p, equivalent=False)
    np.testing.assert_allclose(r.time_s, np.arange(21) * 1e-3, atol=1e-12)
    assert r.nodes_mm.shape == (21, 221, 2)
    np.testing.assert_array_equal(r.nodes_mm[0], read_speechart(spk).mesh.nodes)
    rest = r.lambda_mm[0]
    np.testing.assert_allclose(r.lambda_mm[10] - rest, [0, -10, 0, -5, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(r.lambda_mm[5] - rest, [0, -5, 0, -2.5, 0, 0, 0], atol=1e-9)
    assert np.linalg.norm(r.nodes_mm[-1] - r.nodes_mm[0], axis=1).max() > 0.05  # it moved
    assert r.config["start"] == "rest" and r.config["plan"]["deltaLambdaGGA"] == [-10.0]
