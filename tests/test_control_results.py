"""Sequence strings, timing, target checks and the result measures (no simulation needed)."""
import re

import numpy as np
import pytest

import tongue_ti
from tongue_ti.model import control
from tongue_ti.errors import InputError
from tongue_ti.engine.results import SimulationResult


def test_parse_sequence_picks_front_k_after_i():
    assert control.parse_sequence("aka").consonant_target == "k_back"
    assert control.parse_sequence("uki").consonant_target == "k_back"
    assert control.parse_sequence("ika").consonant_target == "k_front"
    assert control.parse_sequence("IKI").v1 == "i"
    assert control.parse_sequence("aka", k_target="k_front").consonant_target == "k_front"


@pytest.mark.parametrize("bad, match", [("axa", "unknown phoneme 'x'"), ("ak", "V1-k-V2"),
                                        ("kak", "V1-k-V2"), ("", "V1-k-V2")])
def test_bad_sequences_name_the_problem(bad, match):
    with pytest.raises(ValueError, match=match):
        control.parse_sequence(bad)


def test_timing_table_one_and_overrides():
    t = control.Timing()
    assert t.total_ms == 460.0
    assert np.allclose(t.knots_s(), [0, 0.15, 0.18, 0.28, 0.31, 0.46])
    t2 = control.Timing.from_any({"trans": 60, "k_hold": 50})
    assert (t2.vc_transition_ms, t2.cv_transition_ms, t2.k_hold_ms) == (60, 60, 50)
    with pytest.raises(ValueError, match="v1_hold_ms"):
        control.Timing(v1_hold_ms=-5)
    # the package's own error, still a KeyError for code that caught those
    with pytest.raises(InputError, match="timing_ms key='holdd' is not a timing key; allowed: .*hold"):
        control.Timing.from_any({"holdd": 3})


def test_schedule_is_constant_rate_between_targets():
    targets = {k: np.full(7, float(i + 30)) for i, k in enumerate(control.TARGET_NAMES)}
    seq = control.parse_sequence("ika")
    t, lam = control.sequence_schedule(seq, targets, control.Timing())
    assert np.allclose(lam[0], targets["i"]) and np.allclose(lam[2], targets["k_front"])
    assert np.allclose(lam[-1], targets["a"])


def test_targets_file_has_every_target_with_provenance():
    doc = control.target_document()
    assert set(doc["targets"]) == set(control.TARGET_NAMES)
    assert "procedure" in doc["provenance"]
    model = tongue_ti.TongueModel.default()
    resolved = control.resolve_targets(None, model.muscles.rest_lambda_mm())
    assert all(v.shape == (7,) for v in resolved.values())


def test_k_targets_recruit_sty_ggp_and_a_little_il():
    # §3.1.3: "three muscles are activated, namely the STY, the GGp and, to a lesser extent, the
    # Inferior Longitudinalis"; every other muscle is silent
    doc = control.target_document()["targets"]
    for t in ("k_back", "k_front"):
        assert sorted(doc[t]["recruits"]) == ["GGp", "IL", "STY"]
        f = tongue_ti.equilibrium(t, palate=False).muscle_force_n
        i = {m: k for k, m in enumerate(tongue_ti.model.muscles.MUSCLES)}
        assert f[i["STY"]] > 0.5 and f[i["GGp"]] > 0.5
        assert 0.0 < f[i["IL"]] < 0.25 * min(f[i["STY"]], f[i["GGp"]])
        others = [f[i[m]] for m in ("GGa", "HG", "SL", "VERT")]
        assert max(others) < 0.5, others  # passive stretch only, no command


def test_vowel_targets_stay_off_the_palate():
    from tongue_ti.model.geometry import palate_gap_mm

    model = tongue_ti.TongueModel.default()
    for t, gap in (("i", 1.0), ("a", 1.5), ("u", 1.5)):
        eq = tongue_ti.equilibrium(t, palate=True)
        assert eq.penetration_mm.max() <= 0.0, t
        assert np.nanmin(palate_gap_mm(eq.nodes_mm, model.mesh, model.vocal_tract)) >= gap, t


def test_tongue_centroid_of_a_rectangle():
    # an independent check of geometry.tongue_centroid_mm: the default mesh's node grid mapped
    # onto a 4 x 2 mm rectangle
    from tongue_ti.model.geometry import tongue_centroid_mm

    mesh = tongue_ti.TongueModel.default().mesh
    nodes = mesh.nodes.copy()
    # map the 17 x 13 node grid onto a rectangle [10, 14] x [20, 22]
    col, row = np.divmod(np.arange(mesh.n_nodes), 13)
    nodes[:, 0] = 10.0 + 4.0 * col / 16.0
    nodes[:, 1] = 20.0 + 2.0 * row / 12.0
    assert tongue_centroid_mm(nodes, mesh) == pytest.approx([12.0, 21.0])


def test_a_folded_element_is_recorded_and_warned_about():
    from tongue_ti.engine.simulate import _mesh_quality

    mesh = tongue_ti.TongueModel.default().mesh
    q = mesh.quads[100]
    folded = mesh.nodes.copy()
    folded[q[2]] = folded[q[0]] - 0.3 * (folded[q[2]] - folded[q[0]])  # corner 2 past corner 0
    t = np.array([0.0, 0.001])
    with pytest.warns(RuntimeWarning, match=r"\[test\] element \d+ \(column \d+, row \d+\) folded at t = 1.0 ms"):
        st = _mesh_quality(np.array([mesh.nodes, folded]), mesh, t, "test")
    assert st["worst_jacobian_ratio"] < 0 and st["worst_jacobian_time_s"] == 0.001
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _mesh_quality(mesh.nodes[None], mesh, t[:1], "rest")["worst_jacobian_ratio"] == pytest.approx(1.0)


def test_bad_targets_are_rejected():
    rest = tongue_ti.TongueModel.default().muscles.rest_lambda_mm()
    bad = rest.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="λ_STY=nan is not a finite number"):
        control.resolve_targets({"a": bad}, rest)
    bad = rest.copy()
    bad[0] = 0.1
    with pytest.raises(ValueError, match="λ_GGp = 0.10 mm is outside the allowed range"):
        control.resolve_targets({"a": bad}, rest)
    with pytest.raises(KeyError, match="muscle=.GG. is not a muscle; allowed: GGp, GGa"):
        control.as_lambda_vector({"GG": 1.0})
    with pytest.raises(ValueError, match="has 2 values"):
        control.as_lambda_vector([1.0, 2.0])


def test_simulate_rejects_bad_arguments_before_running():
    with pytest.raises(ValueError, match=r"dt_s=0.01 is out of range; allowed: \[1e-05, 0.002\] s"):
        tongue_ti.simulate("aka", dt_s=0.01)
    with pytest.raises(ValueError, match="dt_s=-1"):
        tongue_ti.simulate("aka", dt_s=-1)
    with pytest.raises(ValueError, match="unknown phoneme 'o'"):
        tongue_ti.simulate("oko")
    with pytest.raises(InputError, match="is not a model parameter; allowed: E_max_pa"):
        tongue_ti.simulate("aka", stiffness=3)
    with pytest.raises(ValueError, match="k_hold_ms"):
        tongue_ti.simulate("aka", timing_ms={"k_hold_ms": float("nan")})


def test_batch_returns_the_failure_of_one_run_and_finishes_the_others():
    from tongue_ti.engine.simulate import SimulationDiverged

    short = dict(dt_s=1e-3, timing_ms={"hold": 60, "k_hold": 60})
    specs = [dict(sequence="aka", max_penetration_mm=1e-6, **short), dict(sequence="aka", **short)]
    failed, ok = tongue_ti.simulate_batch(specs, on_failure="return")
    assert isinstance(failed, SimulationDiverged) and "palate penetration ran away" in str(failed)
    assert "simulation 0" in str(failed)
    single = tongue_ti.simulate("aka", **short)
    assert np.array_equal(ok.nodes_mm, single.nodes_mm)  # the failure does not disturb it
    with pytest.raises(SimulationDiverged, match="palate penetration ran away"):
        tongue_ti.simulate_batch(specs)
    with pytest.raises(ValueError, match="on_failure='ignore'"):
        tongue_ti.simulate_batch(specs, on_failure="ignore")


def synthetic_result(loop_sign=+1):
    """A hand-made trajectory: a forward (counter-clockwise) loop with a contact interval."""
    T, n = 101, 221
    t = np.linspace(0, 0.46, T)
    th = np.linspace(0, 2 * np.pi, T)
    nodes = np.zeros((T, n, 2))
    tracked = (129, 116, 103, 90)
    for j, node in enumerate(tracked):
        nodes[:, node, 0] = 90 + j * 7 + 3 * np.cos(th)
        nodes[:, node, 1] = 110 + loop_sign * 3 * np.sin(th)
    pen = np.zeros((T, n))
    pen[30:60, 116] = 0.05
    return SimulationResult(time_s=t, nodes_mm=nodes, muscle_force_n=np.zeros((T, 7)),
                            contact_force_n=pen * 10, penetration_mm=pen,
                            youngs_modulus_pa=np.full((T, 192), 12250.0), lambda_mm=np.zeros((T, 7)),
                            tracked_nodes=tracked, dt_s=1e-3, sequence="aka")


def test_result_measures_on_known_path(tmp_path):
    r = synthetic_result(+1)
    assert r.closure_index == (30, 59)
    assert r.closure_s == (r.time_s[30], r.time_s[59])
    slide = r.slide_mm()
    p = r.tracked_path_mm()
    assert np.allclose(slide, p[59] - p[30])
    assert np.allclose(r.forward_slide_mm(), -(p[59, :, 0] - p[30, :, 0]))
    assert np.allclose(r.signed_loop_area_mm2(), np.pi * 9, rtol=1e-2)  # circle r = 3
    assert r.loop_orientation() == ["counter-clockwise"] * 4
    assert synthetic_result(-1).loop_orientation() == ["clockwise"] * 4
    assert r.max_penetration_mm() == pytest.approx(0.05)
    assert r.penetration_oscillation_mm() == pytest.approx(0.0)
    path = tmp_path / "r.npz"
    r.save(path)
    back = SimulationResult.load(path)
    for name in ("time_s", "nodes_mm", "penetration_mm", "youngs_modulus_pa"):
        assert np.array_equal(getattr(back, name), getattr(r, name))
    assert back.tracked_nodes == r.tracked_nodes and back.sequence == "aka"


def test_closure_bridges_a_bounce_but_not_a_release():
    r = synthetic_result(+1)
    r.time_s = np.arange(len(r.time_s)) * 1e-3  # records every ms; contact at records 30–59
    # a bounce: 12 ms without contact (13 ms between touches; the whole-tongue dorsum bounces
    # off the palate for 4-12 ms at first touch, research/model_research.md S17)
    r.penetration_mm[31:43] = 0.0
    assert r.closure_index == (30, 59)
    r.penetration_mm[10:13, 116] = 0.05  # an earlier touch, released for 18 ms
    assert r.closure_index == (30, 59)
    r.penetration_mm[31:43] = 0.05
    r.penetration_mm[40:56] = 0.0  # 16 ms without contact splits the closure: the longer part
    assert r.closure_index == (30, 39)


def test_closure_ends_are_interpolated_between_records():
    # the palate distance (linear between records) crosses the touch distance d0 between
    # records 29 and 30 and again between 59 and 60: onset, release and the slide are read there
    from tongue_ti.engine.results import CLOSURE_DISTANCE_MM as d0

    r = synthetic_result(+1)
    t, p = r.time_s, r.tracked_path_mm()
    gap = np.full(len(t), 1.0)
    gap[30:60] = -3 * d0
    gap[29], gap[30], gap[59], gap[60] = 4 * d0, 0.0, 0.0, 4 * d0
    r.palate_distance_mm = gap
    assert r.closure_index == (30, 59)
    on, off = r.closure_s
    assert on == pytest.approx(t[29] + 0.75 * (t[30] - t[29]))  # 3/4 of the way to record 30
    assert off == pytest.approx(t[59] + 0.25 * (t[60] - t[59]))  # 1/4 of the way to record 60
    p_on = p[29] + 0.75 * (p[30] - p[29])
    p_off = p[59] + 0.25 * (p[60] - p[59])
    assert np.allclose(r.slide_mm(), p_off - p_on)
    path = np.concatenate([p_on[None], p[30:60], p_off[None]])
    assert np.allclose(r.slide_path_length_mm(), np.linalg.norm(np.diff(path, axis=0), axis=2).sum(axis=0))


def test_a_graze_just_before_the_closure_belongs_to_it():
    # records 26-27 come within the touch distance without penetrating, 2 ms before the contact
    # at 30: the closure starts at 26 (it used to start at 30 or 26 depending on whether the
    # graze penetrated by a nanometre)
    from tongue_ti.engine.results import CLOSURE_DISTANCE_MM as d0

    r = synthetic_result(+1)
    r.time_s = np.arange(len(r.time_s)) * 1e-3
    gap = np.full(len(r.time_s), 1.0)
    gap[26:28] = 0.5 * d0
    gap[30:60] = -0.05
    r.palate_distance_mm = gap
    assert r.closure_index == (26, 59)
    r.penetration_mm[26, 116] = 1e-9
    assert r.closure_index == (26, 59)
    # a series of grazes 4 ms apart after the release joins it as a chain (the dorsum chatters
    # against the palate, S21), up to a gap longer than CLOSURE_GAP_S (15 ms)
    for a in (62, 66, 70, 74, 95):
        gap[a: a + 2] = 0.5 * d0
    assert r.closure_index == (26, 75)
    # a graze more than CLOSURE_GAP_S (15 ms) before the contact does not join it
    r.penetration_mm[26, 116] = 0.0
    gap[:] = 1.0
    gap[12:14] = 0.5 * d0
    gap[30:60] = -0.05
    assert r.closure_index == (30, 59)


def test_closure_counts_a_dorsum_within_the_touch_distance_as_touching(tmp_path):
    # a grazing closure: after first touch the dorsum hovers nanometres below the palate (the
    # contact force is a few mN), and whether it is just inside or just outside flips with the
    # solver tolerance; within CLOSURE_DISTANCE_MM it still closes the tract
    from tongue_ti.engine.results import CLOSURE_DISTANCE_MM

    r = synthetic_result(+1)
    r.time_s = np.arange(len(r.time_s)) * 1e-3
    r.penetration_mm[36:56] = 0.0  # 20 ms without penetration...
    assert r.closure_index == (30, 35)  # (without distances: the first part, 6 records)
    gap = np.full(len(r.time_s), 2.0)
    gap[30:60] = -0.05
    gap[36:56] = 0.5 * CLOSURE_DISTANCE_MM  # ...but only half of it away
    r.palate_distance_mm = gap
    assert r.closure_index == (30, 59)
    gap[36:56] = 2 * CLOSURE_DISTANCE_MM  # twice as far: the tract opens
    assert r.closure_index == (30, 35)
    # coming near without touching is no closure (25 records, 17 ms after the last contact:
    # longer than the closure's 6)
    gap[76:101] = 0.0
    assert r.closure_index == (30, 35)
    path = tmp_path / "r.npz"
    r.save(path)
    assert np.array_equal(SimulationResult.load(path).palate_distance_mm, gap)


def test_a_diverged_newton_step_is_reported_as_such():
    # the divergence watch's report (status code 4: a node faster than max_speed_mm_s), from an
    # injected status: whether a given strong command diverges depends on the CPU's last bits
    # (research/model_research.md S11, S14), so no test relies on a real divergence
    import importlib

    S = importlib.import_module("tongue_ti.engine.simulate")
    model = tongue_ti.TongueModel.default()
    sim = S.Simulator(model, 1, palate=False)
    dt = model.params.dt_s
    node = model.mesh.node_id(14, 12)
    sim.state.status[0] = [4, 180, node, 3.2e5, 0, 0]
    err = sim.failures(dt, labels=["settle 0 [k_back]"])[0]
    assert isinstance(err, S.SimulationDiverged)
    assert re.search(rf"settle 0 \[k_back\] stopped at t = 90\.00 ms: a Newton step diverged, "
                     rf"node {node} \(column 14, row 12\) moving at 3\.2e\+05 mm/s", str(err))
    sim.state.status[0] = [5, 180, 0, dt / 512, 0, 0]
    assert "even split into sub-steps of" in str(sim.failures(dt)[0])


def test_a_crushed_mesh_is_reported_at_its_most_crushed_element():
    # when several elements break in one step the message names the worst, not the first
    import importlib

    from tongue_ti.engine.simulate import SimulationDiverged

    simulate_module = importlib.import_module("tongue_ti.engine.simulate")
    model = tongue_ti.TongueModel.default()
    sim = simulate_module.Simulator(model, 1, palate=False)
    rest = model.mesh.nodes
    sim.set_schedule(0, [0.0, 1.0], np.array([model.muscles.rest_lambda_mm()] * 2))
    x = rest.copy()
    q = model.mesh.quads[150]
    x[q[2]] += 1.5 * (rest[q[0]] - rest[q[2]])  # folds element 150
    q = model.mesh.quads[20]
    x[q[2]] += 0.97 * (rest[q[0]] - rest[q[2]])  # crushes element 20, less
    sim.set_positions(0, x)
    with pytest.raises(SimulationDiverged, match="crushed or inverted") as err:
        sim.run(1, model.params.dt_s)
    g0 = sim.mesh_arrays.grad0[:, :4]  # centre-point shape gradients, as the kernel's check
    xe = sim.state.x[0][model.mesh.quads]  # (E, 4, 2)
    F = np.einsum("eia,eib->eab", xe, g0)
    det = np.linalg.det(F)
    worst, first = int(np.argmin(det)), int(np.flatnonzero(det <= 0.05)[0])
    assert first != worst  # (naming the first would be wrong here)
    assert f"element {worst} " in str(err.value)


def test_quality_on_the_result_and_its_summary_row(tmp_path):
    from tongue_ti.engine.export import summary_row

    r = synthetic_result(+1)
    assert r.ok and r.quality_warnings() == [] and r.worst_jacobian_ratio is None  # not recorded
    r.stats.update(worst_jacobian_ratio=-0.05, worst_jacobian_element=139,
                   worst_jacobian_time_s=0.333, unconverged_steps=3, steps=920, split_steps=2)
    r.config = {"params": {"newton_iterations": 10}}
    assert r.folded and not r.ok and r.unconverged_steps == 3 and r.split_steps == 2
    assert r.quality() == {"ok": False, "folded": True, "worst_jacobian_ratio": -0.05,
                           "unconverged_steps": 3, "split_steps": 2}
    notes = r.quality_warnings()
    assert notes[0].startswith("element 139 folded (Gauss-point det J / rest -0.05 at 333 ms)")
    assert notes[1] == "Newton did not converge in 3 of 920 steps (newton_iterations=10)"
    row = summary_row(r)
    assert {k: row[k] for k in r.quality()} == r.quality() and r.summary()["folded"] is True
    # split steps alone (the robust step's sub-steps converged) leave a result ok
    r.stats.update(worst_jacobian_ratio=0.4, unconverged_steps=0)
    assert r.ok and not r.folded and r.split_steps == 2
    # a partial result is never ok, and says where it stopped, also after a round trip
    r.stats.update(partial=True, failed_at_s=0.186, failure="palate penetration ran away")
    r.save(tmp_path / "p.npz")
    back = SimulationResult.load(tmp_path / "p.npz")
    assert back.partial and not back.ok and back.failed_at_ms == pytest.approx(186.0)
    assert back.quality()["failed_at_ms"] == pytest.approx(186.0)
    assert back.quality_warnings()[0] == "partial: the run failed at t = 186.00 ms"


def test_a_fold_warns_with_the_package_warning_class():
    from tongue_ti.errors import QualityWarning
    from tongue_ti.engine.simulate import _mesh_quality

    mesh = tongue_ti.TongueModel.default().mesh
    q = mesh.quads[100]
    folded = mesh.nodes.copy()
    folded[q[2]] = folded[q[0]] - 0.3 * (folded[q[2]] - folded[q[0]])
    with pytest.warns(QualityWarning):  # a RuntimeWarning subclass the CLI turns into one line
        _mesh_quality(np.array([mesh.nodes, folded]), mesh, np.array([0.0, 1e-3]), "t")
    assert issubclass(QualityWarning, RuntimeWarning)


def test_a_failed_run_carries_its_partial_result():
    from tongue_ti.engine.simulate import SimulationDiverged

    short = dict(dt_s=1e-3, timing_ms={"hold": 60, "k_hold": 60})
    failed, = tongue_ti.simulate_batch([dict(sequence="aka", max_penetration_mm=1e-6, **short)],
                                       on_failure="return")
    assert isinstance(failed, SimulationDiverged)
    assert failed.reason.startswith("palate penetration ran away at t = ")
    assert "simulation" not in failed.reason and str(failed).startswith("simulation 0")
    part = failed.partial
    assert part.partial and not part.ok and part.failed_at_ms == pytest.approx(1e3 * failed.time_s)
    assert part.time_s[-1] == pytest.approx(failed.time_s)  # up to the failing record
    assert len(part.time_s) == part.nodes_mm.shape[0] == part.penetration_mm.shape[0]
    assert part.max_penetration_mm() > 1e-6  # the record that broke the limit is the last one
    assert (part.penetration_mm[:-1].max(axis=1) <= 1e-6).all()


def _interrupt_second_chunk(monkeypatch):
    # Ctrl-C arriving during a run's second kernel launch (the settles, which record nothing,
    # are not counted): Python raises it when the launch returns
    from tongue_ti.kernels.state import BatchState

    real, calls = BatchState.run, []

    def run(self, step0, n_steps, dt_s, *, rec_every=1, implicit=True):
        out = real(self, step0, n_steps, dt_s, rec_every=rec_every, implicit=implicit)
        if rec_every < 1 << 30:
            calls.append(step0)
            if len(calls) == 2:
                raise KeyboardInterrupt
        return out

    monkeypatch.setattr(BatchState, "run", run)


def test_an_interrupted_run_keeps_the_records_before_the_interrupt(monkeypatch):
    long = dict(hold=400)  # 960 ms: two kernel launches of 0.5 s
    full = tongue_ti.simulate("aka", timing_ms=long)
    _interrupt_second_chunk(monkeypatch)
    with pytest.raises(tongue_ti.SimulationInterrupted) as err:
        tongue_ti.simulate("aka", timing_ms=long)
    assert isinstance(err.value, KeyboardInterrupt)
    part = err.value.partial[0]
    assert part.partial and "interrupted (Ctrl-C) at t = 500 ms" in part.stats["failure"]
    n = len(part.time_s)
    assert n == 501 and part.failed_at_ms == pytest.approx(500.0)
    assert np.array_equal(part.nodes_mm, full.nodes_mm[:n])  # the same run up to there
