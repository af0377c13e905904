"""What every part of a run configuration shares: its error, the checks of keys and numbers,
and reading and writing TOML (the standard library reads TOML; tomli-w writes it)."""
from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path

try:  # Python ≥ 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

from ..model.control import Timing
from ..model.muscles import MUSCLES
from ..model.params import ModelParams

PARAM_DEFAULTS = {f.name: f.default for f in fields(ModelParams)}
TIMING_KEYS = tuple(f.name for f in fields(Timing))
TIMING_ALIASES = ("hold", "trans", "k_hold")
MAX_SWEEP_RUNS = 5000


class ConfigError(ValueError):
    """A configuration value or key a user can fix (the message says which and how)."""


def valid_names(keys) -> str:
    return ", ".join(keys)


def finite_number(value, name) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} = {value!r} must be a number")
    if not math.isfinite(value):
        raise ConfigError(f"{name} = {value!r} is not finite; give a finite number")
    return float(value)


def check_keys(table, valid, where):
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table of key = value pairs, got {table!r}")
    for key in table:
        if key not in valid:
            raise ConfigError(f"unknown key {key!r} in {where}; valid: {valid_names(valid)}")


def read_toml(path: Path, what: str, hint: str) -> dict:
    """The parsed TOML document at ``path``; a missing file or bad TOML is a ConfigError that
    says what the file was for and how to fix it."""
    if path.is_dir():
        raise ConfigError(f"{what} {str(path)!r} is a directory; give a .toml file")
    if not path.is_file():
        raise ConfigError(f"{what} {str(path)!r} not found; check the path")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what} {str(path)!r} is not UTF-8 text (byte "
                          f"0x{exc.object[exc.start]:02x} at position {exc.start}); save it as "
                          "UTF-8") from None
    except OSError as exc:
        raise ConfigError(f"{what} {str(path)!r} cannot be read: {exc.strerror}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc}); {hint}") from None


def toml_plain(value):
    """``value`` as the types tomli-w writes (numpy scalars become numbers, tuples lists);
    a non-finite number or another type is a ConfigError."""
    if isinstance(value, bool) or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ConfigError(f"cannot write the non-finite value {value!r}")
        return value
    if isinstance(value, (list, tuple)):
        return [toml_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): toml_plain(v) for k, v in value.items()}
    if hasattr(value, "item"):  # numpy scalar
        return toml_plain(value.item())
    raise ConfigError(f"cannot write {type(value).__name__} {value!r} to TOML")


def dumps_toml(doc: dict) -> str:
    """TOML text of nested dicts of numbers, strings, booleans and lists (tomli-w); NumPy scalars
    become numbers, tuples lists.

    Parameters
    ----------
    doc : dict
        The document.

    Returns
    -------
    str

    Raises
    ------
    ConfigError
        For a non-finite number or a value of another type.
    """
    import tomli_w

    return tomli_w.dumps(toml_plain(doc))


def check_param(name, value, where="model"):
    """A ModelParams value of the right type (finite numbers, integers, strings, 7 forces)."""
    default = PARAM_DEFAULTS[name]
    label = f"{where} {name}" if where.startswith("-") else f"[{where}] {name}"
    if isinstance(default, tuple):  # F_sat_n: a list of 7 or a {muscle: N} table
        if isinstance(value, dict):
            unknown = sorted(set(value) - set(MUSCLES))
            if unknown:
                raise ConfigError(f"{label}: unknown muscle(s) {unknown}; valid: {valid_names(MUSCLES)}")
            merged = dict(zip(MUSCLES, default))
            merged.update({m: finite_number(v, f"{label}.{m}") for m, v in value.items()})
            return tuple(merged[m] for m in MUSCLES)
        if not isinstance(value, (list, tuple)) or len(value) != len(MUSCLES):
            raise ConfigError(f"{label} needs {len(MUSCLES)} forces in N ({valid_names(MUSCLES)}) "
                              f"or a table {{GGp = 2.8, ...}}, got {value!r}")
        return tuple(finite_number(v, f"{label}[{k}]") for k, v in enumerate(value))
    if isinstance(default, bool):
        if isinstance(value, str) and value.lower() in ("true", "false"):
            return value.lower() == "true"  # from the command line
        if not isinstance(value, bool):
            raise ConfigError(f"{label} = {value!r} must be true or false")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{label} = {value!r} must be a string")
        return value
    if isinstance(default, int):
        number = finite_number(value, label)
        if number != int(number):
            raise ConfigError(f"{label} = {value!r} must be a whole number")
        return int(number)
    return finite_number(value, label)
