"""Issue 27, item 1: a run's result is the same alone or in any batch, bit for bit.

A batch used to step every run to the longest run's end and record it there: the shorter runs
got the longer ones' records (961 for a 460 ms [iki]), so every measure over "all records" (the
loop areas) depended on the batch, and so did the solver counts."""
import math

import numpy as np
import pytest

import tongue_ti
from tongue_ti.engine.simulate import simulate_batch

ARRAYS = ("time_s", "nodes_mm", "muscle_force_n", "contact_force_n", "penetration_mm",
          "youngs_modulus_pa", "lambda_mm", "palate_distance_mm")
LONG_IKI = {"sequence": "iki", "timing_ms": {"hold": 400}}  # 960 ms against [iki]'s 460 ms


def _same_row(a, b):
    assert a.keys() == b.keys()
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), k
        else:
            assert x == y, (k, x, y)


def assert_same_result(got, alone):
    for name in ARRAYS:
        x, y = getattr(got, name), getattr(alone, name)
        assert x.shape == y.shape, (name, x.shape, y.shape)
        assert np.array_equal(x, y, equal_nan=True), name  # bit for bit (no tolerance)
    assert got.stats == alone.stats
    assert got.config == alone.config
    _same_row(got.summary_row(), alone.summary_row())


@pytest.fixture(scope="module")
def alone():
    tongue_ti.init(arch="cpu")
    return {"iki": tongue_ti.simulate("iki"), "aka": tongue_ti.simulate("aka")}


def test_a_shorter_run_is_the_same_in_a_batch_with_a_longer_one(alone):
    iki = alone["iki"]
    assert len(iki.time_s) == 461 and iki.time_s[-1] == pytest.approx(0.46)
    # the short run first, last, and between others: its records, solver counts and every
    # measure (the loop areas of all four nodes) are those of the run alone
    for specs, at in ((["iki", LONG_IKI], 0), ([LONG_IKI, "aka", "iki"], 2)):
        out = simulate_batch(specs)
        assert_same_result(out[at], iki)
        assert len(out[at].time_s) == 461
        if "aka" in specs:
            assert_same_result(out[1], alone["aka"])
        longer = out[specs.index(LONG_IKI)]
        assert len(longer.time_s) == 961 and longer.stats["steps"] == 1920


def test_a_completed_run_is_whole_in_an_interrupted_batch(alone, monkeypatch):
    # Ctrl-C during the batch's third launch: the state of the first two (920 steps, 460 ms)
    # is kept.  [iki] had ended there, so it is complete (its 461 records, not a partial); the
    # longer run is the partial, up to 460 ms
    from tongue_ti.kernels.state import BatchState

    real, calls = BatchState.run, []

    def run(self, step0, n_steps, dt_s, *, rec_every=1, implicit=True):
        out = real(self, step0, n_steps, dt_s, rec_every=rec_every, implicit=implicit)
        if rec_every < 1 << 30:  # (not the settles)
            calls.append((step0, n_steps))
            if len(calls) == 3:
                raise KeyboardInterrupt
        return out

    monkeypatch.setattr(BatchState, "run", run)
    with pytest.raises(tongue_ti.SimulationInterrupted) as err:
        simulate_batch(["iki", LONG_IKI])
    # the launches stop where a run ends: 500 steps (the chunk), then [iki]'s end at 920
    assert calls[:2] == [(0, 500), (500, 420)]
    iki, long_part = err.value.partial
    assert not iki.partial and iki.ok
    assert_same_result(iki, alone["iki"])
    assert long_part.partial and len(long_part.time_s) == 461
    assert long_part.failed_at_ms == pytest.approx(460.0)


def test_the_engine_stops_each_simulation_at_its_own_end():
    # Simulator.run(end_steps=...): a simulation of 0 steps keeps its start record, one of 6
    # steps is the one run alone for 6 (records, state and step count), while a third goes on
    from tongue_ti.engine import Simulator
    from tongue_ti.kernels.layout import S_STEPS

    model = tongue_ti.TongueModel.default()
    rest = model.muscles.rest_lambda_mm()
    lam = np.array([rest, 0.8 * rest])  # a contraction from the rest shape: the tongue moves

    def sim_of(batch):
        sim = Simulator(model, batch=batch, palate=True, n_records=11)
        for b in range(batch):
            sim.set_schedule(b, [0.0, 0.01], lam)
        return sim

    alone = sim_of(1)
    alone.run(6, 1e-3)
    both = sim_of(3)
    both.run(10, 1e-3, end_steps=[0, 6, 10], chunk_steps=4)
    s, a = both.state, alone.state
    assert np.array_equal(s.rec_x[0, 0], model.mesh.nodes) and not s.rec_x[0, 1:].any()
    assert np.array_equal(s.rec_x[1], a.rec_x[0]) and np.array_equal(s.x[1], a.x[0])
    assert not np.array_equal(s.x[2], s.x[1])  # (the third went on moving)
    assert list(s.stats[:, S_STEPS]) == [0, 6, 10] and a.stats[0, S_STEPS] == 6
    assert np.array_equal(s.stats[1], a.stats[0])


def test_a_settled_posture_is_the_same_alone_or_in_a_batch(monkeypatch):
    # the settle of a run's starting posture is batched too (a settled posture is paused while
    # the others go on): computed afresh, without the memory or disk cache
    import importlib
    from dataclasses import asdict

    from tongue_ti.engine import equilibrium_cache
    from tongue_ti.model.control import load_targets

    sim_mod = importlib.import_module("tongue_ti.engine.simulate")  # (tongue_ti.engine.simulate: the function)

    monkeypatch.setenv(equilibrium_cache.ENV_SWITCH, "0")
    monkeypatch.setattr(sim_mod, "_equilibrium_cache", {})
    table = load_targets()
    alone = sim_mod.equilibria([table["i"]])[0]
    monkeypatch.setattr(sim_mod, "_equilibrium_cache", {})
    batch = sim_mod.equilibria([table["a"], table["i"]])
    got, want = asdict(batch[1]), asdict(alone)
    for k, v in want.items():
        if isinstance(v, np.ndarray):
            assert np.array_equal(got[k], v), k
        else:
            assert got[k] == v, k
    assert batch[0].settle_time_s != alone.settle_time_s or not np.array_equal(
        batch[0].nodes_mm, alone.nodes_mm)  # (the others are other postures)
