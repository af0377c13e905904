"""Property-based tests of the input layer (issue 27): random configuration files, --timing, --set
and --param strings and λ vectors are accepted or refused with an error the CLI turns into one
line and exit code 2 (never a traceback, never exit 1), and every refusal names the field.

In-process, on the parsing functions the CLI and the Python API share; bounded examples, no
deadline (the shared machine's timing varies), so the file takes a few seconds."""
import math
import string

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from tongue_ti import cli  # noqa: E402
from tongue_ti.engine.config import (MODEL_KEYS, PARAM_DEFAULTS, SECTIONS, SOLVER_KEYS,  # noqa: E402
                                     TIMING_ALIASES, TIMING_KEYS, TOP_LEVEL_KEYS, Config, tomllib,
                                     validate_simulate_kwargs)
from tongue_ti.engine.config import sweep_runs  # noqa: E402
from tongue_ti.engine.sweep_axes import parse_sweep_axis  # noqa: E402
from tongue_ti.model.control import TARGET_NAMES, Timing  # noqa: E402
from tongue_ti.model.muscles import MUSCLES  # noqa: E402

CHECK = settings(max_examples=60, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow])
USER_ERRORS = cli.USER_ERRORS  # what main() turns into one line and exit code 2


def refused(call):
    """The error ``call`` raised (None when it accepted): any other kind fails the test, as it
    would be a traceback and exit code 1 from the CLI."""
    try:
        call()
    except USER_ERRORS as exc:
        text = cli.error_text(exc)
        assert text and "Traceback" not in text
        return text
    return None


numbers = st.one_of(st.integers(-10 ** 6, 10 ** 6),
                    st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0, -1, 1e-300, 1e300, 0.5, 150, 1e9]))
number_text = st.one_of(numbers.map(repr), st.sampled_from(["", " ", "nan", "inf", "-0", "1e",
                                                            "0x10", "1,2", "1:2:3", "abc"]))
names = st.one_of(st.sampled_from(TIMING_KEYS + TIMING_ALIASES + tuple(PARAM_DEFAULTS)),
                  st.text(string.ascii_letters + "_.", min_size=1, max_size=12))


# -- --timing ----------------------------------------------------------------------------------
timing_items = st.lists(st.tuples(st.sampled_from(TIMING_KEYS + TIMING_ALIASES + ("hld", "")),
                                  number_text), max_size=6)


@CHECK
@given(timing_items, st.sampled_from([",", ", ", ";"]))
def test_timing_option(items, sep):
    text = sep.join(f"{k}={v}" for k, v in items)
    error = refused(lambda: Config(sequence="aka").merged(timing=cli.timing_option(text)))
    if error is not None:
        assert "--timing" in error or "timing" in error, error


@CHECK
@given(st.dictionaries(st.sampled_from(TIMING_KEYS + TIMING_ALIASES + ("x_ms",)),
                       st.one_of(numbers, st.text(max_size=3), st.none(), st.booleans()),
                       max_size=6))
def test_timing_dict(table):
    error = refused(lambda: Timing.from_any(table))
    if error is not None:
        assert "timing" in error, error
    else:
        t = Timing.from_any(table)
        assert all(math.isfinite(v) and v >= 0 for v in vars(t).values())


# -- --set -------------------------------------------------------------------------------------
@CHECK
@given(st.lists(st.tuples(names, st.one_of(number_text, st.sampled_from(
    ["true", "false", "corotational", "1,2,3,4,5,6,7", "1,2"]))), max_size=3))
def test_set_option(items):
    texts = [f"{k}={v}" for k, v in items]

    def call():
        Config(sequence="aka").merged(params=cli.set_option(texts))

    error = refused(call)
    if error is not None:
        assert "--set" in error or any(k in error for k, _ in items), error


# -- --param -----------------------------------------------------------------------------------
axis_names = st.one_of(
    st.sampled_from(["k_back.GGp", "a.STY", "k_front.backward", "i.forward", "timing.hold",
                     "timing.trans", "E_max_pa", "dt_s", "newton_iterations", "F_sat_n",
                     "formulation", "k_back.XX", "q.GGp", "timing.x"]),
    names)
axis_values = st.one_of(
    st.tuples(number_text, number_text, st.integers(-2, 12).map(str)).map(":".join),
    st.lists(number_text, min_size=1, max_size=4).map(",".join),
    st.sampled_from(["", ":", "1:2", "1:2:3:4", "0:0:1", "1:2:1", "1:2:1000000000"]))


@CHECK
@given(axis_names, axis_values)
def test_param_option(name, values):
    text = f"{name}={values}"

    def call():
        axis = parse_sweep_axis(text)
        if len(axis.values) <= 12:  # each point is checked like a run (λ ranges, time step)
            sweep_runs(Config(sequence="aka"), [axis])

    error = refused(call)
    if error is not None:
        parts = [p for p in name.strip().split(".") if p]
        assert any(p in error for p in parts) or "sweep parameter" in error, error


# -- λ vectors ---------------------------------------------------------------------------------
lam = st.floats(allow_nan=True, allow_infinity=True, min_value=None, max_value=None)


@CHECK
@given(st.sampled_from(TARGET_NAMES),
       st.one_of(st.lists(st.one_of(lam, st.floats(5, 120)), min_size=0, max_size=9),
                 st.dictionaries(st.sampled_from(MUSCLES + ("XX",)), st.one_of(lam, st.floats(5, 120)),
                                 max_size=8)))
def test_lambda_vectors(target, vector):
    error = refused(lambda: validate_simulate_kwargs({"sequence": "aka",
                                                      "targets": {target: vector}}))
    if error is not None:
        assert target in error or "targets" in error, error


# -- configuration files -----------------------------------------------------------------------
scalars = st.one_of(numbers.filter(lambda x: not isinstance(x, float) or math.isfinite(x)),
                    st.booleans(), st.text(max_size=6), st.lists(st.integers(0, 3), max_size=8))
section_keys = {"timing": TIMING_KEYS + TIMING_ALIASES, "model": MODEL_KEYS,
                "solver": SOLVER_KEYS, "targets": TARGET_NAMES, "sweep": ("params", "out")}


@st.composite
def documents(draw):
    doc = {}
    for key in draw(st.lists(st.sampled_from(TOP_LEVEL_KEYS + SECTIONS + ("colour",)),
                             unique=True, max_size=4)):
        if key in section_keys:
            keys = section_keys[key] + ("nope",)
            if key == "targets":
                value = {t: draw(st.dictionaries(st.sampled_from(MUSCLES + ("XX",)),
                                                 st.one_of(st.floats(5, 120), scalars),
                                                 max_size=3))
                         for t in draw(st.lists(st.sampled_from(keys), unique=True, max_size=2))}
            else:
                value = draw(st.dictionaries(st.sampled_from(keys), scalars, max_size=3))
            doc[key] = draw(st.one_of(st.just(value), scalars)) if draw(st.booleans()) else value
        else:
            doc[key] = draw(st.one_of(scalars, st.sampled_from(["aka", "iki", "k_back", ""])))
    return doc


def dotted_keys(doc):
    out = set()
    for k, v in doc.items():
        out.add(str(k))
        if isinstance(v, dict):
            out |= dotted_keys(v)
    return out


@CHECK
@given(documents())
def test_configuration_documents(doc):
    error = refused(lambda: Config.from_dict(doc, source="study.toml"))
    if error is not None:
        named = dotted_keys(doc) | {"top level"}
        assert any(k and k in error for k in named), (doc, error)


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.text(alphabet=string.printable + "λé\x00", max_size=60))
def test_configuration_file_text(tmp_path, text):
    path = tmp_path / "study.toml"
    path.write_text(text, encoding="utf-8")
    error = refused(lambda: Config.from_file(path))
    if error is not None:
        try:
            tomllib.loads(text)
        except tomllib.TOMLDecodeError:
            assert str(path) in error and "not valid TOML" in error, error
