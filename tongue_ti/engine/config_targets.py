"""The targets of a run configuration: a speaker's model and default targets, a [targets]
table checked against the muscles, and a targets file."""
from __future__ import annotations

import functools
from pathlib import Path

from ..model.control import TARGET_NAMES
from ..model.muscles import MUSCLES
from .config_base import ConfigError, check_keys, finite_number, read_toml, valid_names


def speaker_model(path):
    """The tongue of a SPEECHart speaker file, loaded once per process.

    Parameters
    ----------
    path : str or pathlib.Path
        A SPEECHart ``*_model.xml`` file.

    Returns
    -------
    TongueModel

    Raises
    ------
    ConfigError
        When the file does not exist.
    tongue_ti.model.speechart.SpeechartError
        When it is not a speaker model (a ``ValueError``; the message names the file and the
        field).
    """
    return _speaker_model(str(Path(path).resolve()))


@functools.lru_cache(maxsize=8)
def _speaker_model(path):
    from ..model.params import TongueModel

    if not Path(path).is_file():
        raise ConfigError(f"speaker file {path!r} not found; give a SPEECHart model file "
                          "(*_model.xml, e.g. av_model.xml of the SPEECHart demo speakers)")
    return TongueModel.from_speechart(path)


def default_target_lambdas(speaker=None, targets_file=None) -> dict:
    """The shipped targets (or a targets file's) as tables, for the default tongue or a speaker.

    Parameters
    ----------
    speaker : str or pathlib.Path, optional
        A SPEECHart speaker file: the targets for its tongue (a file made for other rest λ
        carries over as fractions of rest λ, :func:`tongue_ti.model.control.targets_for_rest`).
    targets_file : str or pathlib.Path, optional
        A targets file (default ``tongue_ti/data/targets.json``).

    Returns
    -------
    dict
        {target: {muscle: λ (mm)}}.
    """
    from ..model.control import load_targets, targets_for_rest

    if speaker is None and targets_file is None:
        table = load_targets()
    else:
        from ..model.params import TongueModel

        model = speaker_model(speaker) if speaker else TongueModel.default()
        try:
            table = targets_for_rest(model.muscles.rest_lambda_mm(), targets_file)
        except ValueError as exc:
            raise ConfigError(exc.args[0] if exc.args else str(exc)) from None
    return {name: dict(zip(MUSCLES, map(float, lam))) for name, lam in table.items()}


def check_target_table(name, table, where=None, base=None) -> dict:
    """A full λ table for one target from a partial one.

    Parameters
    ----------
    name : str
        The target ("k_back").
    table : dict or sequence
        {muscle: λ (mm)} for some muscles, or 7 values.
    where : str, optional
        Where the table came from, for messages (default ``[targets.<name>]``).
    base : dict, optional
        {target: {muscle: λ}} that muscles left out keep (default the shipped targets).

    Returns
    -------
    dict
        {muscle: λ (mm)} for all seven muscles.

    Raises
    ------
    ConfigError
        For an unknown target or muscle, a wrong count or a value that is not a finite number.
    """
    where = where or f"[targets.{name}]"
    if name not in TARGET_NAMES:
        raise ConfigError(f"unknown target {name!r} in {where}; valid: {valid_names(TARGET_NAMES)}")
    if isinstance(table, (list, tuple)):
        if len(table) != len(MUSCLES):
            raise ConfigError(f"{where}: λ needs {len(MUSCLES)} values ({valid_names(MUSCLES)})")
        table = dict(zip(MUSCLES, table))
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table of muscle = λ (mm) pairs, got {table!r}")
    for key in table:
        if key not in MUSCLES:
            raise ConfigError(f"unknown muscle {key!r} in {where}; valid: {valid_names(MUSCLES)}")
    full = dict((base or default_target_lambdas())[name])
    full.update({m: finite_number(v, f"{where} {m}") for m, v in table.items()})
    return full


def read_target_file(path, name, base=None) -> dict:
    """The λ table of one target from a TOML file.

    Parameters
    ----------
    path : str or pathlib.Path
        The file: ``GGp = 30.5`` … at the top level or under a ``[lambda_mm]`` table.
    name : str
        The target it is for.
    base : dict, optional
        {target: {muscle: λ}} that muscles left out keep (default the shipped targets).

    Returns
    -------
    dict
        {muscle: λ (mm)} for all seven muscles.

    Raises
    ------
    ConfigError
        For a missing file, bad TOML, an unknown muscle or a bad value.
    """
    path = Path(path)
    doc = read_toml(path, "target file", "write one 'GGp = 30.5' line per muscle")
    if "lambda_mm" in doc:
        check_keys(doc, ("lambda_mm", "description"), str(path))
        doc = doc["lambda_mm"]
    return check_target_table(name, doc, where=str(path), base=base)
