"""Bad input to the Python API: a clear error of the package's own kind (a ValueError or
TypeError subclass) naming the parameter, the value as given and what is allowed, raised before
anything runs (no Taichi kernel is launched by any of these)."""
import numpy as np
import pytest

import tongue_ti
from tongue_ti.model import control
from tongue_ti.errors import InputError, InputTypeError, check_bool, check_real, distinct_format
from tongue_ti.model import ModelParams


def k_back():
    return control.load_targets()["k_back"]


@pytest.mark.parametrize("kwargs, kind, words", [
    (dict(palate="no"), InputTypeError, ["palate='no'", "True or False"]),
    (dict(palate=1), InputTypeError, ["palate=1"]),
    (dict(targets={"kk": [40.0] * 7}), InputError, ["targets=['kk']", "'k_back'"]),
    (dict(targets=[[40.0] * 7]), InputTypeError, ["targets=", "dict"]),
    (dict(targets={"k_back": {**dict(zip(tongue_ti.model.muscles.MUSCLES, [40.0] * 7)), "GGp": "abc"}}),
     InputTypeError, ["target 'k_back': λ_GGp='abc'", "a number in mm"]),
    (dict(targets={"k_back": ["30"] * 7}), InputTypeError, ["λ_GGp='30'", "is a str"]),
    (dict(targets={"k_back": "30"}), InputTypeError, ["target 'k_back'", "not a λ vector"]),
    (dict(targets={"k_back": [40.0] * 6}), InputError, ["has 6 values"]),
    (dict(dt_s="0.0005"), InputTypeError, ["dt_s='0.0005'", "is a str"]),
    (dict(dt_s=True), InputTypeError, ["dt_s=True"]),
    (dict(timing_ms={"hold": "150"}), InputTypeError, ["timing_ms['hold']='150'"]),
    (dict(timing_ms={"trans": float("nan")}), InputError, ["not a finite number"]),
    (dict(timing_ms={"hold": 1e9}), InputError, ["total duration", "60000 ms"]),
    (dict(newton_iterations=0), InputError, ["newton_iterations=0", "allowed: [1, 1000]"]),
    (dict(newton_iterations=2.5), InputTypeError, ["whole number"]),
    (dict(chord_check="yes"), InputTypeError, ["chord_check='yes'"]),
    (dict(E_max_pa="1e5"), InputTypeError, ["E_max_pa='1e5'"]),
])
def test_bad_simulate_arguments(kwargs, kind, words):
    with pytest.raises(kind) as err:
        tongue_ti.simulate("aka", **kwargs)
    assert isinstance(err.value, ValueError)  # the CLI and old callers catch ValueError
    for w in words:
        assert w in str(err.value), str(err.value)


@pytest.mark.parametrize("call, words", [
    (lambda: tongue_ti.simulate("aka", timing_ms={"holdx": 1.0}), "timing_ms key='holdx'"),
    (lambda: tongue_ti.simulate("aka", stiffness=3), "model parameter='stiffness'"),
    (lambda: tongue_ti.simulate("aka", targets={"a": {"GGp": 30.0, "XX": 1.0}}), "muscle='XX'"),
    (lambda: tongue_ti.equilibrium("zz"), "target='zz' is not a known target"),
    (lambda: tongue_ti.simulate_batch([{"seq": "aka"}]), "has no 'sequence' key"),
    (lambda: tongue_ti.TongueModel.default().with_params(foo=1), "model parameter='foo'"),
])
def test_unknown_names_are_input_errors_and_key_errors(call, words):
    # an unknown name is the package's input error (one line in the CLI), and still a KeyError
    from tongue_ti.errors import UnknownNameError

    with pytest.raises(UnknownNameError) as err:
        call()
    assert isinstance(err.value, InputError) and isinstance(err.value, KeyError)
    assert words in str(err.value) and "allowed: " in str(err.value)
    assert not str(err.value).startswith(("'", '"'))  # not KeyError's quoted form


def test_lambda_range_message_tells_the_value_from_its_limit():
    rest = tongue_ti.TongueModel.default().muscles.rest_lambda_mm()
    lam = k_back().copy()
    lam[0] = 0.39999 * rest[0]
    with pytest.raises(ValueError) as err:
        control.check_lambda(lam, rest, "target 'k_back'")
    msg = str(err.value)
    value, lo = msg.split("λ_GGp = ")[1].split(" mm")[0], msg.split("range [")[1].split(",")[0]
    assert value != lo and float(value) < float(lo), msg


def test_distinct_format():
    assert distinct_format(17.6457, 17.6501, 70.6) == ["17.646", "17.650", "70.600"]
    assert distinct_format(5.0, 17.65, 70.61) == ["5.00", "17.65", "70.61"]
    assert distinct_format(17.65, 17.65)[0] == "17.65"  # equal values need no more digits


def test_check_helpers():
    assert check_real("x", np.float64(2.0), lo=0) == 2.0 and check_bool("p", np.bool_(True)) is True
    with pytest.raises(InputError, match="out of range"):
        check_real("x", -1.0, "x >= 0", lo=0)
    with pytest.raises(InputError, match="not a finite"):
        check_real("x", float("inf"))
    assert check_real("x", float("inf"), finite=False) == float("inf")
    with pytest.raises(InputTypeError):
        check_bool("p", "False")


def test_a_batch_whose_records_do_not_fit_is_refused_before_it_runs(monkeypatch):
    import importlib

    S = importlib.import_module("tongue_ti.engine.simulate")  # the module, not the function
    monkeypatch.setattr(S, "equilibria", lambda *a, **k: pytest.fail("settled before the check"))
    specs = [dict(sequence="aka", timing_ms={"hold": 29_000})] * 64
    with pytest.raises(InputError, match=r"would record \d+\.\d GiB"):
        tongue_ti.simulate_batch(specs)


def test_model_params_defaults_pass_their_own_checks():
    p = ModelParams()
    assert p.replace(newton_iterations=3).newton_iterations == 3
    assert p.replace(thickness_mm=1).thickness_mm == 1  # an int where a float belongs is fine


@pytest.mark.parametrize("call, kind, words", [
    (lambda: tongue_ti.simulate("aka", timing_ms=[150, 30]), InputTypeError,
     ["timing_ms=[150, 30]", "is a list", "a dict of durations in ms"]),
    (lambda: tongue_ti.simulate(123), InputTypeError, ["sequence=123", "not a string"]),
    (lambda: tongue_ti.simulate_batch("aka"), InputTypeError,
     ["specs='aka'", "is a single str", "a list of sequence strings"]),
    (lambda: tongue_ti.simulate_batch({"sequence": "aka"}), InputTypeError, ["is a single dict"]),
    (lambda: tongue_ti.simulate("aka", model="default"), InputTypeError,
     ["model='default'", "tongue_ti.TongueModel"]),
    (lambda: tongue_ti.equilibrium("a", palate="yes"), InputTypeError,
     ["palate='yes'", "True or False"]),
])
def test_bad_api_arguments_are_refused_before_anything_runs(call, kind, words, monkeypatch):
    import importlib

    S = importlib.import_module("tongue_ti.engine.simulate")
    monkeypatch.setattr(S, "equilibria", lambda *a, **k: pytest.fail("settled before the check"))
    with pytest.raises(kind) as err:
        call()
    assert isinstance(err.value, (ValueError, TypeError))
    for w in words:
        assert w in str(err.value), str(err.value)


# -- SimulationResult.load on files it cannot read ---------------------------------------------
ARRAYS = ("time_s", "nodes_mm", "muscle_force_n", "contact_force_n", "penetration_mm",
          "youngs_modulus_pa", "lambda_mm")


def _write_bad_file(path, kind):
    if kind == "text":
        path.write_text("time_s,node1_x_mm\n0.0,88.5\n")
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "binary":
        path.write_bytes(bytes(range(256)) * 4)
    elif kind == "foreign":
        np.savez(path, a=np.arange(3))
    elif kind == "npy":
        with open(path, "wb") as fh:
            np.save(fh, np.arange(3))
    elif kind in ("truncated", "meta"):
        meta = "{not json" if kind == "meta" else '{"tracked_nodes": [1]}'
        np.savez_compressed(path, meta=np.array(meta), **{k: np.zeros((50, 3, 2)) for k in ARRAYS})
        if kind == "truncated":
            path.write_bytes(path.read_bytes()[:400])
    elif kind == "directory":
        path.mkdir()


@pytest.mark.parametrize("kind, problem", [
    ("text", "is a text file, not a .npz archive"),
    ("empty", "is empty"),
    ("binary", "is not a .npz archive"),
    ("foreign", "is a .npz of other arrays (missing meta, time_s"),
    ("npy", "holds a single array (.npy)"),
    ("truncated", "is a truncated or damaged .npz archive"),
    ("meta", "has unreadable metadata"),
    ("directory", "is a directory"),
    ("missing", "does not exist"),
])
def test_load_names_the_file_and_what_it_expected(tmp_path, kind, problem):
    path = tmp_path / f"{kind}.npz"
    _write_bad_file(path, kind)
    with pytest.raises(InputError) as err:
        tongue_ti.SimulationResult.load(path)
    msg = str(err.value)
    assert f"path={str(path)!r} {problem}" in msg, msg
    assert "a .npz file written by SimulationResult.save" in msg
    for leak in ("allow_pickle", "BadZipFile", "EOFError", "KeyError"):
        assert leak not in msg, msg


def test_a_truncated_member_is_reported_not_raised_raw(tmp_path):
    # the archive's directory is intact but a member's compressed data is cut short
    import zipfile

    path = tmp_path / "r.npz"
    np.savez_compressed(path, meta=np.array("{}"), **{k: np.random.default_rng(0).random((50, 30, 2))
                                                       for k in ARRAYS})
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as z:
        info = z.getinfo("nodes_mm.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + 200
    data[start: start + 500] = bytes(500)  # zeros inside the deflate stream
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match="damaged or truncated|unreadable metadata"):
        tongue_ti.SimulationResult.load(path)


def test_config_file_not_utf8_names_the_file(tmp_path):
    from tongue_ti.engine.config import ConfigError, load_config

    path = tmp_path / "study.toml"
    path.write_bytes("# Zunge: Lösung\nsequence = 'aka'\n".encode("latin-1"))
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert str(path) in str(err.value) and "is not UTF-8 text" in str(err.value)
    assert "codec" not in str(err.value)
