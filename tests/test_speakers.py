"""Speakers (issue 16 items 2-4): targets carried over as fractions of rest λ, a speaker's
targets file through ``simulate(..., targets=...)``, one speaker's [aka], the CLI's
``--speaker``/``--targets`` and the report's behaviour without the speaker files.

The SPEECHart files are GPL-3.0 data beside the repository (``../shared/speechart/``), read from
there; the tests that need them skip without that folder.  Runs use a 1 ms step and a short
timing to stay cheap.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tongue_ti import TongueModel, cli, simulate
from tongue_ti.engine import config as cfgmod
from tongue_ti.model.control import (TARGET_NAMES, load_targets, resolve_targets, target_document,
                               target_fractions)
from tongue_ti.errors import InputError
from tongue_ti.model.muscles import MUSCLES

SPEAKER_DIR = Path(__file__).resolve().parents[2] / "shared" / "speechart"
SPEAKER = SPEAKER_DIR / "cs_model.xml"
needs_speakers = pytest.mark.skipif(not SPEAKER_DIR.is_dir(),
                                    reason=f"no SPEECHart speaker files in {SPEAKER_DIR}")
# a short V1-[k]-V2 (ms): enough for a closure, a fraction of Table I's 460 ms
SHORT = {"hold": 40.0, "trans": 30.0, "k_hold": 60.0}
SHORT_CLI = "hold=40,trans=30,k_hold=60"


@pytest.fixture(scope="module")
def speaker():
    return cfgmod.speaker_model(SPEAKER)


@needs_speakers
def test_targets_carry_over_as_fractions_of_rest(speaker):
    rest = speaker.muscles.rest_lambda_mm()
    default_rest = TongueModel.default().muscles.rest_lambda_mm()
    assert not np.allclose(rest, default_rest, atol=0.1)  # another anatomy
    carried = resolve_targets(None, rest)
    fractions = target_fractions()
    for name in TARGET_NAMES:
        np.testing.assert_allclose(carried[name] / rest, fractions[name], rtol=1e-12)
    # the default tongue keeps the shipped λ exactly (not a round trip through fractions)
    shipped = load_targets()
    for name, lam in resolve_targets(None, default_rest).items():
        assert np.array_equal(lam, shipped[name])
    # a {name: λ} override is taken as given, the others carried over
    over = resolve_targets({"a": carried["a"] * 0.99}, rest)
    np.testing.assert_allclose(over["a"], carried["a"] * 0.99)
    np.testing.assert_allclose(over["k_back"], carried["k_back"])


def _cheap_grids():
    """Two grid points per recruited muscle: a cheap calibration that goes through the whole
    procedure."""
    from tongue_ti.studies.calibration import DEFAULT_GRIDS, Grid

    return {k: Grid(g.recruits, tuple((ax[len(ax) // 3], ax[2 * len(ax) // 3]) for ax in g.axes),
                    g.fixed) for k, g in DEFAULT_GRIDS.items()}


@needs_speakers
def test_speaker_targets_file_round_trip(speaker, tmp_path):
    from tongue_ti.studies.calibration import calibrate_speaker, velopalatal_junction_mm

    out = tmp_path / "cs_targets.json"
    doc = calibrate_speaker(SPEAKER, out, verbose=False, grids=_cheap_grids())
    assert out.is_file() and json.loads(out.read_text()) == json.loads(json.dumps(doc))
    assert set(doc["targets"]) == set(TARGET_NAMES)
    # the criteria are listed per target, each with a verdict and the amount it misses by
    for name in TARGET_NAMES:
        rows = doc["criteria"][name]
        assert rows and all(isinstance(r["holds"], bool) and r["holds"] == (r["shortfall"] <= 0)
                            for r in rows)
        assert doc["all_criteria_hold"][name] == all(r["holds"] for r in rows)
    # the criteria were measured against the speaker's own junction
    junction = velopalatal_junction_mm(speaker.vocal_tract)
    assert doc["speaker"]["junction_mm"] == pytest.approx(list(junction))
    # the file is what simulate() and the CLI read
    rest = speaker.muscles.rest_lambda_mm()
    table = resolve_targets(str(out), rest)
    for name in TARGET_NAMES:
        want = [doc["targets"][name]["lambda_mm"][m] for m in MUSCLES]
        np.testing.assert_allclose(table[name], want, rtol=0, atol=1e-12)
    assert target_document(out)["rest_lambda_mm"]["GGp"] == pytest.approx(rest[0], abs=1e-4)
    res = simulate("aka", model=speaker, targets=out, dt_s=1e-3, timing_ms=SHORT)
    np.testing.assert_allclose(res.config["targets"]["k_back"], table["k_back"], atol=1e-12)
    assert res.config["speaker"] == str(SPEAKER.resolve())
    assert np.isfinite(res.nodes_mm).all()


@needs_speakers
def test_one_speaker_aka_runs_without_fold_or_divergence(speaker):
    from tongue_ti.studies.speakers import sequence_row

    res = simulate("aka", model=speaker, dt_s=1e-3)
    assert res.ok, res.quality_warnings()
    assert np.isfinite(res.nodes_mm).all()
    assert res.stats["worst_jacobian_ratio"] > 0
    row = sequence_row("cs", "aka", res, speaker)
    assert row["status"] == "ok" and row["problem"] == ""
    assert row["node3_loop"] in ("clockwise", "counter-clockwise")
    for m in MUSCLES:
        assert 0.0 <= row[f"{m}_peak_force_n"] < 10.0


@needs_speakers
def test_cli_simulate_and_targets_with_speaker(tmp_path, capsys, speaker):
    rc = cli.main(["targets", "--speaker", str(SPEAKER), "--no-equilibrium"])
    out = capsys.readouterr().out
    assert rc == 0
    rest = speaker.muscles.rest_lambda_mm()
    assert f"speaker {SPEAKER}" in out and "fractions of rest" in out
    assert "rest     " + "".join(f"{v:9.2f}" for v in rest) in out
    carried = resolve_targets(None, rest)
    assert "k_back   " + "".join(f"{v:8.2f}{'*' if v < rest[k] - 1e-9 else ' '}"
                                 for k, v in enumerate(carried["k_back"])) in out

    npz = tmp_path / "r.npz"
    rc = cli.main(["simulate", "aka", "--speaker", str(SPEAKER), "--dt-ms", "1", "--timing",
                   SHORT_CLI, "--out", str(npz)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "[aka]  speaker cs  palate on" in out
    saved = cfgmod.read_config(tmp_path / "r.config.toml")
    assert saved.speaker == str(SPEAKER.resolve())
    kw = saved.simulate_kwargs()
    assert kw["model"].source == str(SPEAKER.resolve())
    np.testing.assert_allclose([kw["targets"]["k_back"][m] for m in MUSCLES], carried["k_back"])


@needs_speakers
def test_sweep_with_speaker_shifts_the_speakers_targets(tmp_path, capsys, speaker):
    base = cfgmod.Config(sequence="aka", speaker=str(SPEAKER))
    runs = cfgmod.sweep_runs(base, ["k_back.STY=-1:1:2"])
    carried = resolve_targets(None, speaker.muscles.rest_lambda_mm())["k_back"]
    sty = MUSCLES.index("STY")
    assert [kw["targets"]["k_back"]["STY"] for _, kw in runs] == pytest.approx(
        [carried[sty] - 1.0, carried[sty] + 1.0])
    assert all(kw["model"] is speaker for _, kw in runs)
    out = tmp_path / "s.csv"
    rc = cli.main(["sweep", "aka", "--speaker", str(SPEAKER), "--param", "k_back.STY=-1:1:2",
                   "--dt-ms", "1", "--timing", SHORT_CLI, "--out", str(out), "--quiet"])
    assert rc == 0, capsys.readouterr().err
    import csv

    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 2 and all(r["status"] in ("ok", "warning") for r in rows)
    assert cfgmod.read_config(tmp_path / "s.config.toml").speaker == str(SPEAKER.resolve())


def test_bad_speaker_or_targets_path_is_one_clear_line(tmp_path, capsys):
    missing = tmp_path / "nobody_model.xml"
    rc = cli.main(["simulate", "aka", "--speaker", str(missing)])
    err = capsys.readouterr().err
    assert rc == 2 and "--speaker" in err and str(missing) in err and "not found" in err
    bad = tmp_path / "bad_model.xml"
    bad.write_text("<modelData><tongue/></modelData>")
    rc = cli.main(["simulate", "aka", "--speaker", str(bad)])
    err = capsys.readouterr().err
    assert rc == 2 and str(bad) in err and err.count("\n") == 1
    rc = cli.main(["targets", "--targets", str(tmp_path / "none.json"), "--no-equilibrium"])
    err = capsys.readouterr().err
    assert rc == 2 and "none.json" in err and "not a file" in err
    junk = tmp_path / "junk.json"
    junk.write_text(json.dumps({"targets": {"k_mid": {}}, "rest_lambda_mm": {}}))
    with pytest.raises(InputError, match="k_mid"):
        resolve_targets(str(junk), TongueModel.default().muscles.rest_lambda_mm())
    with pytest.raises(InputError, match="not a file"):
        simulate("aka", targets=str(tmp_path / "absent.json"))


def test_report_without_speaker_files_says_so(tmp_path, monkeypatch):
    from tongue_ti.studies import speakers

    monkeypatch.setenv(speakers.SPEAKER_DIR_ENV, str(tmp_path / "absent"))
    assert speakers.speaker_files() == {}
    claims = speakers.speaker_claims([], {}, speakers_found=False)
    assert len(claims) == 1 and claims[0].holds is None and claims[0].beyond_paper
    assert "not found" in claims[0].measured
    html = speakers.table_html([], speakers_found=False)
    assert "were not found" in html and str(tmp_path / "absent") in html
    assert speakers.read_rows(tmp_path) == {"rows": [], "calibrations": {}, "speakers": []}


def test_a_target_on_the_range_edge_stays_inside_it():
    """A grid point at 0.40 × rest λ (the [k] grid's end) is written and carried over inside
    the allowed range, not 5e-5 mm outside it by rounding."""
    from tongue_ti.studies.calibration import _stored_mm
    from tongue_ti.model.control import LAMBDA_RANGE_OF_REST, check_lambda

    rest = np.array([50.16347, 48.75121, 52.48093, 79.51234, 79.53311, 68.37456, 18.51299])
    lo, hi = LAMBDA_RANGE_OF_REST
    for r in rest:
        assert lo * r <= _stored_mm(lo * r, r) <= lo * r + 1e-4
        assert hi * r - 1e-4 <= _stored_mm(hi * r, r) <= hi * r
    edge = np.array([_stored_mm(lo * r, r) for r in rest])
    check_lambda(edge, rest)  # does not raise
    with pytest.raises(ValueError, match="outside the allowed range"):
        check_lambda(edge - 1e-3, rest)
