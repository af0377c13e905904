"""Jaw and hyoid motion as inputs (issue 29 item 1): what the bones carry, the schedules, the
kernels' prescribed supports, and that the defaults give the old results."""
import numpy as np
import pytest

import tongue_ti
from tongue_ti.engine.motion import (Motion, interp_right, kernel_schedule, knots_motion,
                                     per_target, sequence_motion)
from tongue_ti.errors import InputError, UnknownNameError
from tongue_ti.kernels import layout
from tongue_ti.model.control import Timing, parse_sequence
from tongue_ti.model.jaw import DEFAULT_CONDYLE_MM, jaw_contours, jaw_rig, node_weights
from tongue_ti.model.mesh import tongue_centroid_mm

MODEL = tongue_ti.TongueModel.default()


def _rotation_deg(a, b):
    """The angle (deg) that turns the vector a into b."""
    return np.degrees(np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b))


# -- what the bones carry (no Taichi) ----------------------------------------------------------
def test_the_mandible_carries_the_insertion_and_the_hyoid_its_nodes():
    mesh = MODEL.mesh
    w = node_weights(mesh, "mandible")
    assert np.all(w[mesh.mandible_nodes] == [1.0, 0.0])  # row 0: the genioglossus origins
    assert np.all(w[mesh.hyoid_nodes] == [0.0, 1.0])
    col0 = [n for n in mesh.floor_nodes if n // mesh.n_rows == 0]
    front = [n for n in mesh.floor_nodes if n // mesh.n_rows == mesh.n_columns - 1]
    assert np.all(w[front] == [1.0, 0.0])  # the sublingual floor rides on the jaw
    # the mouth floor hangs between the two: mandible at the front, hyoid at the back
    assert np.allclose(w[col0].sum(axis=1), 1.0) and np.all(np.diff(w[col0, 1]) > 0)
    free = np.setdiff1d(np.arange(mesh.n_nodes), np.union1d(mesh.fixed_nodes, mesh.floor_nodes))
    assert not w[free].any()
    # SPEECHart's carriage (the default): the jaw carries every support, the hyoid adds on its own
    t = node_weights(mesh)
    assert np.all(t[np.union1d(mesh.fixed_nodes, mesh.floor_nodes), 0] == 1.0)
    assert np.array_equal(t[:, 1], w[:, 1])
    rig = jaw_rig(MODEL)
    carriers = {c for c in rig.point_carriers if c is not None}
    assert carriers == {"skull", "hyoid+mandible"}  # styloid; the HG and IL origins
    own = jaw_rig(MODEL.with_params(jaw_carries="mandible"))
    assert {c for c in own.point_carriers if c is not None} == {"skull", "hyoid"}
    assert tuple(rig.condyle_mm) == DEFAULT_CONDYLE_MM


def test_positive_jaw_angles_open_the_mouth():
    rig = jaw_rig(MODEL)
    vt = MODEL.vocal_tract
    moved = jaw_contours(vt, rig, jaw_deg=10.0)
    edge = int(np.argmax(vt.lower_incisor[:, 1]))
    d = moved["lower_incisor"][edge] - vt.lower_incisor[edge]
    assert d[1] < -10 and d[0] > 0  # down and back
    # a rigid turn: every distance kept, by 10° counter-clockwise (model frame)
    for name in ("mandible", "lower_incisor"):
        a, b = np.asarray(getattr(vt, name)), moved[name]
        assert np.allclose(np.linalg.norm(np.diff(a, axis=0), axis=1),
                           np.linalg.norm(np.diff(b, axis=0), axis=1))
        k = len(a) // 2  # (the incisor's outline is closed)
        assert _rotation_deg(a[k] - a[0], b[k] - b[0]) == pytest.approx(10.0)
    # the condyle glides forward and down as the jaw opens; the skull stays
    assert np.all(rig.condyle_at(15.0) - rig.condyle_mm == pytest.approx([-6.0, -2.0]))
    shifted = jaw_contours(vt, rig, hyoid_mm=(1.0, -2.0))
    assert np.allclose(shifted["hyoid"] - vt.hyoid, [1.0, -2.0])
    assert np.allclose(shifted["mandible"], vt.mandible)
    lips = jaw_contours(vt, rig, protrusion_mm=3.0)
    assert np.allclose(lips["upper_lip"] - vt.upper_lip, [-3.0, 0.0])
    # the hyoid turns with the jaw where the jaw carries it (the default), not otherwise
    assert not np.allclose(moved["hyoid"], vt.hyoid)
    own = jaw_rig(MODEL.with_params(jaw_carries="mandible"))
    assert np.allclose(jaw_contours(vt, own, jaw_deg=10.0)["hyoid"], vt.hyoid)


# -- the schedules (no Taichi) -----------------------------------------------------------------
def test_per_target_values_by_name_place_or_held():
    seq = parse_sequence("aka")
    assert per_target("jaw_deg", 5, seq) == [5.0] * 3
    assert per_target("jaw_deg", {"a": 8, "k": 3}, seq) == [8.0, 3.0, 8.0]
    assert per_target("jaw_deg", {"a": 8, "V2": 1}, seq) == [8.0, 0.0, 1.0]  # a place wins
    assert per_target("jaw_deg", {"k_back": 2}, seq) == [0.0, 2.0, 0.0]
    assert per_target("hyoid_mm", -2, seq) == [(0.0, -2.0)] * 3  # a number is dy
    assert per_target("hyoid_mm", {"k": (1, -1)}, seq)[1] == (1.0, -1.0)
    with pytest.raises(UnknownNameError, match="is not a target of \\[aka\\]"):
        per_target("jaw_deg", {"i": 4}, seq)
    with pytest.raises(InputError, match="jaw_deg"):
        per_target("jaw_deg", 90, seq)
    with pytest.raises(InputError, match="pair"):
        per_target("hyoid_mm", (1, 2, 3), seq)
    knots = Timing().knots_s()
    m = sequence_motion(seq, knots, jaw_deg={"a": 6, "k": 2})
    assert np.array_equal(m.times_s, knots) and m.jaw_deg.tolist() == [6, 6, 2, 2, 6, 6]
    assert m.start() == (6.0, 0.0, 0.0) and m.moves_tongue
    assert sequence_motion(seq, knots) is None and sequence_motion(seq, knots, jaw_deg=0) is None
    lips = sequence_motion(seq, knots, lip_protrusion_mm={"k": 2})
    assert lips is not None and not lips.moves_tongue  # drawn only


def test_the_kernel_schedule_keeps_lambda_and_adds_the_bones():
    seq = parse_sequence("aka")
    knots = Timing().knots_s()
    lam = np.arange(42, dtype=float).reshape(6, 7) + 20.0
    t, v = kernel_schedule(knots, lam)  # no motion: λ's own knots, the bones at rest
    assert np.array_equal(t, knots) and np.array_equal(v[:, :7], lam) and not v[:, 7:].any()
    m = sequence_motion(seq, knots, jaw_deg={"k": 4}, hyoid_mm={"k": (0, -2)})
    t, v = kernel_schedule(knots, lam, m)
    assert np.array_equal(t, knots)
    assert np.allclose(v[:, layout.LV_JAW], np.radians([0, 0, 4, 4, 0, 0]))
    assert np.allclose(v[:, layout.LV_HYOID_Y], [0, 0, -2, -2, 0, 0])
    # a half-cosine ramp: more knots, λ still linear through them, the bones on the cosine
    c = sequence_motion(seq, knots, "cosine", jaw_deg={"k": 4})
    t, v = kernel_schedule(knots, lam, c)
    assert len(t) == 6 + 2 * 11 and np.all(np.diff(t) >= 0)
    for k in range(7):
        assert np.allclose(v[:, k], np.interp(t, knots, lam[:, k]))
    mid = 0.5 * (knots[1] + knots[2])
    assert c.at(mid)["jaw_deg"][0] == pytest.approx(2.0)
    assert c.at(knots[1] + 0.25 * (knots[2] - knots[1]))["jaw_deg"][0] == pytest.approx(
        2.0 * (1 - np.cos(np.pi / 4)))
    # low-level knots of their own times; held before and after
    k = knots_motion([[0.0, 0.0, 0.0, 0.0], [0.05, 5.0, 1.0, -1.0]])
    t, v = kernel_schedule(knots, lam, k)
    assert 0.05 in t and np.allclose(v[t >= 0.05, layout.LV_JAW], np.radians(5.0))
    assert interp_right([0.0, 1.0, 1.0, 2.0], [0.0, 1.0, 3.0, 3.0], 1.0) == 3.0  # (a jump)
    with pytest.raises(InputError, match="motion_knots"):
        knots_motion([[0.1, 0, 0, 0], [0.0, 1, 0, 0]])
    with pytest.raises(InputError, match="motion_knots"):
        knots_motion([[0.0, 1, 0]])


def test_a_study_file_and_the_cli_give_the_motion(tmp_path):
    from tongue_ti.cli.options import motion_option
    from tongue_ti.engine.config import Config, ConfigError, config_from_result

    path = tmp_path / "jaw.toml"
    path.write_text('sequence = "aka"\n[motion]\njaw_deg = { a = 6, k = 3 }\n'
                    'hyoid_mm = [0.0, -1.0]\nramp = "cosine"\n')
    cfg = Config.from_file(path)
    kw = cfg.simulate_kwargs()
    assert kw["jaw_deg"] == {"a": 6, "k": 3} and kw["hyoid_mm"] == [0.0, -1.0]
    assert kw["motion_ramp"] == "cosine"
    assert Config.from_dict(cfg.to_dict()).motion == cfg.motion
    merged = cfg.merged(motion={"knots": [[0, 0, 0, 0], [0.1, 4, 0, 0]]})
    assert set(merged.motion) == {"knots", "ramp"}
    with pytest.raises(ConfigError, match="unknown|valid"):
        Config.from_dict({"motion": {"jaw": 3}})
    with pytest.raises(ConfigError, match="both"):
        Config.from_dict({"motion": {"jaw_deg": 3, "knots": [[0, 0, 0, 0]]}})
    assert motion_option(["5"], "--jaw-deg", False) == 5.0
    assert motion_option(["a=6", "k=3"], "--jaw-deg", False) == {"a": 6.0, "k": 3.0}
    assert motion_option(["k=0,-2"], "--hyoid-mm", True) == {"k": [0.0, -2.0]}
    with pytest.raises(ConfigError, match="not both"):
        motion_option(["5", "a=6"], "--jaw-deg", False)
    with pytest.raises(ConfigError, match="DX,DY"):
        motion_option(["1"], "--hyoid-mm", True)
    # a result's motion reruns from its configuration: its knots and ramp
    m = sequence_motion(parse_sequence("aka"), Timing().knots_s(), "cosine", jaw_deg={"k": 2})
    back = config_from_result({"sequence": "aka", "motion": m.to_dict()}).simulate_kwargs()
    again = knots_motion(back["motion_knots"], back["motion_ramp"])
    t = np.linspace(0, 0.5, 101)
    assert np.allclose(again.at(t)["jaw_deg"], m.at(t)["jaw_deg"])


# -- the kernels ---------------------------------------------------------------------------------
def _silent_simulator(model, x0):
    from tongue_ti.engine import Simulator

    sim = Simulator(model, batch=1, palate=False, n_records=64)
    lam = 2.0 * model.muscles.rest_lambda_mm()  # every muscle silent
    sim.set_schedule(0, [0.0], lam[None])
    sim.set_positions(0, x0)
    return sim


def test_a_rigid_turn_of_the_supports_and_the_tongue_gives_no_elastic_force():
    model = MODEL  # jaw_carries="tongue": every support turns with the jaw
    rig = jaw_rig(model)
    X = np.asarray(model.mesh.nodes)
    turned = rig.jaw_points(X, 10.0)  # the whole mesh, rigidly
    sim = _silent_simulator(model, turned)
    sim.set_motion(0, Motion.held(10.0))
    s = sim.state
    floors = s.mesh.floor_y > 0.5 * layout.NO_FLOOR_MM
    s.support[0, floors, layout.SUP_FLOOR] = turned[floors, 1]  # (as the step sets them)
    h = 1e-3
    _, _, _, grad = s.step_potential(np.zeros_like(X), turned, np.zeros_like(X), 0.0, h)
    free = s.mesh.free > 0
    force = -grad / h  # the total force at rest velocity: tissue, floor, muscles
    # the same boundary turned with the tongue left at rest pulls hard
    _, _, _, grad0 = s.step_potential(np.zeros_like(X), rig.carried_nodes(X, 10.0),
                                      np.zeros_like(X), 0.0, h)
    assert np.abs(force[free]).max() < 1e-9
    assert np.abs(grad0[free] / h).max() > 1e-2
    # and stepped with the jaw held there, the turned tongue stays where it is
    sim.set_positions(0, turned)
    sim.run(40, 5e-4)
    assert np.abs(sim.state.rec_x[0, :41] - turned).max() < 1e-8


def test_the_fixed_nodes_follow_the_jaw_and_the_hyoid_step_by_step():
    rig = jaw_rig(MODEL)
    X = np.asarray(MODEL.mesh.nodes)
    sim = _silent_simulator(MODEL, X)
    ramp = knots_motion([[0.0, 0.0, 0.0, 0.0], [0.02, 4.0, 0.5, -1.0]])
    sim.set_motion(0, ramp)
    sim.run(60, 5e-4, rec_every=2)
    fixed = MODEL.mesh.fixed_nodes
    t = np.arange(31) * 1e-3
    for i in (0, 5, 10, 20, 30):
        v = ramp.at(t[i])
        want = rig.carried_nodes(X, v["jaw_deg"][0], v["hyoid_mm"][0])
        assert np.abs(sim.state.rec_x[0, i, fixed] - want[fixed]).max() < 1e-9
    # the floors went down with the jaw: no floor node was held above them
    floors = MODEL.mesh.floor_nodes
    level = sim.state.support[0, floors, layout.SUP_FLOOR]
    assert np.all(level < MODEL.mesh.nodes[floors, 1])
    assert sim.state.par[0, layout.P_MOTION] == 1.0
    assert sim.result(0).config["motion"]["condyle_mm"] == list(rig.condyle_mm)


def test_a_jaw_opening_lowers_the_tongue():
    e0 = tongue_ti.equilibrium("a")
    e1 = tongue_ti.equilibrium("a", jaw_deg=10.0)
    mesh = MODEL.mesh
    d = mesh.dorsal_nodes
    fixed = mesh.fixed_nodes
    rig = jaw_rig(MODEL)
    want = rig.carried_nodes(mesh.nodes, 10.0)
    assert np.abs(e1.nodes_mm[fixed] - want[fixed]).max() < 1e-9
    # the jaw carries the whole tongue: the dorsum's highest point goes down 8.2 mm, the [a]
    # posture turned with the jaw but for the floors, which stay level (0.22 mm on average)
    assert 5.0 < e0.nodes_mm[d, 1].max() - e1.nodes_mm[d, 1].max() < 12.0
    assert np.linalg.norm(e1.nodes_mm - rig.jaw_points(e0.nodes_mm, 10.0), axis=1).mean() < 0.5
    # the jaw carrying only the mandible's own: the blade and tip ride the jaw, the tongue as a
    # whole goes down, but the dorsum's top hardly (the root, held at the hyoid, is pushed up as
    # the insertion swings back); with the hyoid lowered too it goes down 4.8 mm
    own = MODEL.with_params(jaw_carries="mandible")
    e0 = tongue_ti.equilibrium("a", model=own)
    e1 = tongue_ti.equilibrium("a", model=own, jaw_deg=10.0)
    drop = (tongue_centroid_mm(e0.nodes_mm, mesh) - tongue_centroid_mm(e1.nodes_mm, mesh))[1]
    assert 2.0 < drop < 6.0  # 3.6 mm
    blade = e0.nodes_mm[d[-3:], 1] - e1.nodes_mm[d[-3:], 1]
    assert np.all((blade > 10.0) & (blade < 20.0))  # 14.7–17.1 mm
    assert abs(e0.nodes_mm[d, 1].max() - e1.nodes_mm[d, 1].max()) < 2.0  # 0.7 mm
    e2 = tongue_ti.equilibrium("a", model=own, jaw_deg=10.0, hyoid_mm=(0.0, -5.0))
    assert 3.0 < e0.nodes_mm[d, 1].max() - e2.nodes_mm[d, 1].max() < 8.0


def test_without_motion_the_runs_are_the_old_ones_bit_for_bit():
    plain = tongue_ti.simulate("aka")
    assert "motion" not in plain.config
    zero = tongue_ti.simulate("aka", jaw_deg=0, hyoid_mm=(0.0, 0.0))
    assert np.array_equal(plain.nodes_mm, zero.nodes_mm)
    # a run with the jaw moving runs beside it (another kernel instance, another batch) and
    # leaves it as it was
    both = tongue_ti.simulate_batch(["aka", dict(sequence="aka", jaw_deg={"a": 2, "k": 1})])
    assert np.array_equal(plain.nodes_mm, both[0].nodes_mm)
    moved = both[1]
    assert moved.config["motion"]["jaw_deg"] == [2, 2, 1, 1, 2, 2]
    assert not np.allclose(moved.nodes_mm[0], plain.nodes_mm[0], atol=0.1)


def test_figures_draw_the_jaw_where_the_run_put_it():
    from types import SimpleNamespace

    from tongue_ti.reports.figures_draw import vocal_tract_at

    m = sequence_motion(parse_sequence("aka"), Timing().knots_s(), jaw_deg={"a": 6, "k": 2})
    fake = SimpleNamespace(time_s=np.array([0.0, 0.2]),
                           config={"motion": {**m.to_dict(), "condyle_mm": list(DEFAULT_CONDYLE_MM)}})
    vt0, vt1 = vocal_tract_at(fake, MODEL, 0), vocal_tract_at(fake, MODEL, 1)
    base = MODEL.vocal_tract
    k = len(base.lower_incisor) // 2

    def turn(vt):
        return _rotation_deg(base.lower_incisor[k] - base.lower_incisor[0],
                             vt.lower_incisor[k] - vt.lower_incisor[0])

    assert turn(vt0) == pytest.approx(6.0) and turn(vt1) == pytest.approx(2.0)
    assert np.array_equal(vt0.hard_palate, base.hard_palate)
    assert vocal_tract_at(SimpleNamespace(time_s=[0.0], config={}), MODEL) is base


def test_a_speakers_condyle_is_its_files():
    from tongue_ti.studies.speakers import speaker_dir

    path = speaker_dir() / "m1_model.xml"
    if not path.is_file():
        pytest.skip(f"no SPEECHart speaker files in {speaker_dir()}")
    model = tongue_ti.TongueModel.from_speechart(path)
    rig = jaw_rig(model)
    assert rig.condyle_mm == pytest.approx([135.206050039671, 128.133902310077])
