"""Bad input to the Python API: a clear error of the package's own kind (a ValueError or
TypeError subclass) naming the parameter, the value as given and what is allowed, raised before
anything runs (no Taichi kernel is launched by any of these)."""
import numpy as np
import pytest

import tongue_ti
from tongue_ti import control
from tongue_ti.errors import InputError, InputTypeError, check_bool, check_real, distinct_format
from tongue_ti.model import ModelParams


def k_back():
    return control.load_targets()["k_back"]


@pytest.mark.parametrize("kwargs, kind, words", [
    (dict(palate="no"), InputTypeError, ["palate='no'", "True or False"]),
    (dict(palate=1), InputTypeError, ["palate=1"]),
    (dict(targets={"kk": [40.0] * 7}), InputError, ["targets=['kk']", "'k_back'"]),
    (dict(targets=[[40.0] * 7]), InputTypeError, ["targets=", "dict"]),
    (dict(targets={"k_back": {**dict(zip(tongue_ti.muscles.MUSCLES, [40.0] * 7)), "GGp": "abc"}}),
     InputTypeError, ["target 'k_back': λ_GGp='abc'", "a number in mm"]),
    (dict(targets={"k_back": ["30"] * 7}), InputTypeError, ["λ_GGp='30'", "is a str"]),
    (dict(targets={"k_back": "30"}), InputTypeError, ["target 'k_back'", "not a λ vector"]),
    (dict(targets={"k_back": [40.0] * 6}), InputError, ["has 6 values"]),
    (dict(dt_s="0.0005"), InputTypeError, ["dt_s='0.0005'", "is a str"]),
    (dict(dt_s=True), InputTypeError, ["dt_s=True"]),
    (dict(timing_ms={"hold": "150"}), InputTypeError, ["timing_ms['hold']='150'"]),
    (dict(timing_ms={"trans": float("nan")}), InputError, ["not a finite number"]),
    (dict(timing_ms={"hold": 1e9}), InputError, ["total duration", "60000 ms"]),
    (dict(newton_iterations=0), InputError, ["newton_iterations=0", ">= 1"]),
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

    S = importlib.import_module("tongue_ti.simulate")  # the module, not the function
    monkeypatch.setattr(S, "equilibria", lambda *a, **k: pytest.fail("settled before the check"))
    specs = [dict(sequence="aka", timing_ms={"hold": 29_000})] * 64
    with pytest.raises(InputError, match=r"would record \d+\.\d GiB"):
        tongue_ti.simulate_batch(specs)


def test_model_params_defaults_pass_their_own_checks():
    p = ModelParams()
    assert p.replace(newton_iterations=3).newton_iterations == 3
    assert p.replace(thickness_mm=1).thickness_mm == 1  # an int where a float belongs is fine
