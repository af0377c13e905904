"""The kernel's parameter table (kernels.state.PARAM_COLUMNS): one set of names and defaults,
those of ModelParams."""
from dataclasses import fields

import numpy as np
import pytest

from tongue_ti.errors import UnknownNameError
from tongue_ti.kernels import state as ks
from tongue_ti.kernels import layout
from tongue_ti.model import ModelParams


def test_every_kernel_column_comes_from_one_model_parameter():
    names = [n for n, _, _ in ks.PARAM_COLUMNS]
    cols = [c for _, c, _ in ks.PARAM_COLUMNS]
    assert len(set(names)) == len(names) and len(set(cols)) == len(cols)
    # every column of par but those the engine sets (the run's start time, the jaw and hyoid
    # motion), and nothing beyond it
    assert sorted(cols + list(layout.ENGINE_COLUMNS)) == list(range(layout.N_PAR))
    assert set(names) <= {f.name for f in fields(ModelParams)}


def test_the_defaults_are_model_params_defaults():
    values = ks.kernel_param_values(ModelParams())
    p = ModelParams()
    assert values == {n: getattr(p, n) for n, _, _ in ks.PARAM_COLUMNS}
    # a change names a ModelParams field; an unknown name says so
    assert ks.kernel_param_values(ModelParams(), newton_iterations=3)["newton_iterations"] == 3
    with pytest.raises(UnknownNameError, match="alpha_per_s"):
        ks.kernel_param_values(ModelParams(), alpha_per_s=1.0)
    with pytest.raises(ValueError, match="integrator"):
        ks.kernel_param_values(ModelParams(), integrator="rk4")


def test_set_params_writes_the_encoded_values():
    import tongue_ti
    from tongue_ti.engine import Simulator

    model = tongue_ti.TongueModel.default()
    sim = Simulator(model.with_params(formulation="linear", step_solver="newton"), batch=2)
    par = sim.state.par
    assert par[0, layout.P_ALPHA] == model.params.rayleigh_alpha_per_s
    assert par[0, layout.P_CORO] == 0.0 and par[0, layout.P_POTENTIAL] == 0.0
    assert par[0, layout.P_BDF2] == 1.0 and par[0, layout.P_VOLUME] == 1.0
    assert par[0, layout.P_PRECOND] == layout.PRECOND_BAND
    row0 = par[0].copy()
    sim.state.set_params(model.params, rows=1, time0_s=0.25, preconditioner="jacobi")
    assert par[1, layout.P_PRECOND] == layout.PRECOND_JACOBI and par[1, layout.P_TIME0] == 0.25
    assert par[1, layout.P_CORO] == 1.0 and np.array_equal(par[0], row0)  # only row 1 changed


def test_every_argpack_member_is_an_array_of_its_source_with_the_packs_type():
    # the kernels' argpacks (kernels.step.PACK_MEMBERS) are filled by name from MeshArrays,
    # MuscleArrays, ContactArrays and BatchState: each name exists there with the dtype the
    # pack declares, and run_steps stays within the 64 argument slots Taichi allows on x64
    import tongue_ti
    from tongue_ti.engine import Simulator

    sim = Simulator(tongue_ti.TongueModel.default(), batch=2)
    s = sim.state
    sources = {"mesh": s.mesh, "muscles": s.muscles, "contact": s.contact}
    names = [n for members in layout.PACK_MEMBERS.values() for n in members]
    assert len(set(names)) == len(names)
    for group, members in layout.PACK_MEMBERS.items():
        for name in members:
            value = getattr(sources.get(group, s), name)
            if name == "n_contact":
                assert isinstance(value, int)
                continue
            assert isinstance(value, np.ndarray), (group, name)
            want = np.int32 if name in layout.INT_MEMBERS else np.float64
            assert value.dtype == want, (group, name, value.dtype)
    scalars = 4  # step0, n_steps, rec_every, dt (the template arguments take no slot)
    assert len(layout.PACK_MEMBERS) + len(names) + scalars <= 64


def test_the_record_views_are_the_columns_of_one_record_array():
    import tongue_ti
    from tongue_ti.engine import Simulator

    sim = Simulator(tongue_ti.TongueModel.default(), batch=2)
    s = sim.state
    sim.resize_records(3)
    layout = ks.record_layout(s.mesh.n_nodes, len(s.contact.con_node), s.mesh.n_elements)
    assert s.rec.shape == (2, 3, max(sl.stop for sl, _ in layout.values()))
    for name, (sl, shape) in layout.items():
        view = getattr(s, name)
        assert view.shape == (2, 3) + shape and np.shares_memory(view, s.rec)
    s.rec[1, 2, layout["rec_m"][0].start + 4] = 7.0
    assert s.rec_m[1, 2, 4] == 7.0
    s.rec[0, 1, 2 * 5 + 1] = 3.0  # node 5's y
    assert s.rec_x[0, 1, 5, 1] == 3.0


def test_a_pack_that_outlives_its_taichi_program_frees_nothing_in_the_next():
    # Taichi 1.7 frees an argpack's buffer in whatever program is current when the Python object
    # dies; a pack kept past ti.reset() (a traceback's frame, a reference cycle) must leave the
    # next program's buffers alone (kernels.state._ProgramArgPack)
    import gc

    import tongue_ti
    from taichi.lang import impl

    stale = [ks.pack("contact", ks.ContactArrays.none()) for _ in range(4)]
    assert all(p._runtime() is impl.get_runtime() for p in stale)
    tongue_ti.reset()
    tongue_ti.init(arch="cpu")
    live = ks.pack("contact", ks.ContactArrays.none())
    assert all(p._runtime() is not impl.get_runtime() for p in stale)
    called = []
    original = ks.ArgPack.__del__
    try:
        ks.ArgPack.__del__ = lambda self: called.append(self)
        del stale
        gc.collect()
        assert called == []  # none of the stale packs freed a buffer of this program
    finally:
        ks.ArgPack.__del__ = original
    # and the live one still launches
    from tongue_ti.engine import Simulator

    sim = Simulator(tongue_ti.TongueModel.default(), batch=1)
    sim.run(2, 1e-3)
    assert sim.state.code[0] == 0 and live._runtime() is impl.get_runtime()
