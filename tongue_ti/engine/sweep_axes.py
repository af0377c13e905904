"""The [sweep] section of a run configuration: a swept quantity (:class:`SweepAxis`) parsed
from its text form ("k_back.GGp=-4:4:9", "E_max_pa=8e4,1e5", "timing.trans=20,40");
:func:`tongue_ti.engine.config.sweep_runs` makes the runs of a sweep from them."""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from ..model.control import TARGET_NAMES
from ..model.muscles import MUSCLES
from .config_base import (MAX_SWEEP_RUNS, PARAM_DEFAULTS, TIMING_ALIASES, TIMING_KEYS, ConfigError,
                          check_param, valid_names)


@dataclass(frozen=True)
class SweepAxis:
    """One swept quantity (:func:`parse_sweep_axis`).

    Attributes
    ----------
    text : str
        The axis as given ("k_back.GGp=-4:4:9").
    name : str
        What it sets ("k_back.GGp", "E_max_pa", "timing.trans").
    kind : str
        "lambda_shift" (a target muscle's λ + value mm), "balance_shift" (the target moved
        value mm along the GGp/STY balance, Figures 12–13), "param" (a ModelParams field set
        to value) or "timing" (a Timing key set to value ms).
    values : tuple
        The values.
    target, muscle : str
        The target and muscle (or "backward" / "forward", or the timing key) where they apply.
    """

    text: str
    name: str
    kind: str
    values: tuple
    target: str = ""
    muscle: str = ""

    @property
    def column(self) -> str:
        """The CSV column's name, with the unit ("k_back.GGp_shift_mm")."""
        if self.kind in ("lambda_shift", "balance_shift"):
            return f"{self.name}_shift_mm"
        if self.kind == "timing" and not self.name.endswith("_ms"):
            return f"{self.name}_ms"
        return self.name


SWEEP_HELP = ("NAME=START:STOP:COUNT (COUNT evenly spaced values, both ends included), "
              "NAME=V1,V2,... or NAME=V; NAME is TARGET.MUSCLE (additive shift in mm of that "
              "target's λ, e.g. k_back.GGp=-4:4:9), TARGET.backward / TARGET.forward (shift in mm "
              "along the GGp/STY balance: backward = λ_STY − s, λ_GGp + s), a model or solver "
              "parameter (absolute value, e.g. E_max_pa=8e4:1.2e5:3) or timing.KEY (ms, e.g. "
              "timing.trans=20:40:3)")


def _parse_values(text, label):
    def number(s):
        try:
            v = float(s)
        except ValueError:
            raise ConfigError(f"sweep {label}: {s!r} is not a number; expected {SWEEP_HELP}") from None
        if not math.isfinite(v):
            raise ConfigError(f"sweep {label}: {s!r} is not finite; give finite numbers")
        return v

    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ConfigError(f"sweep {label}: range {text!r} must be START:STOP:COUNT, "
                              "e.g. -4:4:9")
        start, stop = number(parts[0]), number(parts[1])
        try:
            count = int(parts[2])
        except ValueError:
            raise ConfigError(f"sweep {label}: COUNT {parts[2]!r} of {text!r} must be a whole "
                              "number >= 1, e.g. -4:4:9") from None
        if count < 1:
            raise ConfigError(f"sweep {label}: COUNT {count} of {text!r} must be >= 1")
        if count > MAX_SWEEP_RUNS:  # before building the values: COUNT 1e9 would take minutes
            raise ConfigError(f"sweep {label}: COUNT {count} of {text!r} is more than the "
                              f"{MAX_SWEEP_RUNS} runs a sweep may have; use fewer points")
        if count == 1 and start != stop:
            raise ConfigError(f"sweep {label}: {text!r} has COUNT 1 but START != STOP; use "
                              f"{label}={parts[0]} or a COUNT >= 2")
        if count == 1:
            return (start,)
        step = (stop - start) / (count - 1)
        return tuple(start + k * step if k < count - 1 else stop for k in range(count))
    parts = [p for p in text.split(",")]
    if not text or any(not p.strip() for p in parts):
        raise ConfigError(f"sweep {label}: no values in {text!r}; expected {SWEEP_HELP}")
    if len(parts) > MAX_SWEEP_RUNS:
        raise ConfigError(f"sweep {label}: {len(parts)} values, more than the {MAX_SWEEP_RUNS} "
                          "runs a sweep may have; use fewer points")
    return tuple(number(p) for p in parts)


def parse_sweep_axis(text: str) -> SweepAxis:
    """Parse one sweep axis.

    Parameters
    ----------
    text : str
        ``NAME=START:STOP:COUNT`` (COUNT evenly spaced values, both ends included),
        ``NAME=V1,V2,...`` or ``NAME=V``.  NAME is TARGET.MUSCLE (an additive shift in mm of
        that target's λ, e.g. ``k_back.GGp=-4:4:9``), TARGET.backward / TARGET.forward (a
        shift in mm along the GGp/STY balance), a model or solver parameter (an absolute
        value, e.g. ``E_max_pa=8e4:1.2e5:3``) or timing.KEY (ms, e.g.
        ``timing.trans=20:40:3``).

    Returns
    -------
    SweepAxis

    Raises
    ------
    ConfigError
        For anything else (the message gives the grammar).
    """
    if not isinstance(text, str) or "=" not in text:
        raise ConfigError(f"sweep parameter {text!r}: expected {SWEEP_HELP}")
    name, _, spec = (s.strip() for s in text.partition("="))
    spec = spec.strip()
    if "." in name:
        head, _, tail = name.partition(".")
        if head == "timing":
            if tail not in TIMING_KEYS + TIMING_ALIASES:
                raise ConfigError(f"sweep {name}: unknown timing key {tail!r}; valid: "
                                  f"{valid_names(TIMING_KEYS + TIMING_ALIASES)}")
            return SweepAxis(text, name, "timing", _parse_values(spec, name), muscle=tail)
        if head in ("model", "solver"):
            name = tail
        else:
            if head not in TARGET_NAMES:
                raise ConfigError(f"sweep {name}: unknown target {head!r}; valid: "
                                  f"{valid_names(TARGET_NAMES)} (or timing.KEY, or a model parameter)")
            if tail in ("backward", "forward"):
                return SweepAxis(text, name, "balance_shift", _parse_values(spec, name),
                                 target=head, muscle=tail)
            if tail not in MUSCLES:
                raise ConfigError(f"sweep {name}: unknown muscle {tail!r}; valid: "
                                  f"{valid_names(MUSCLES + ('backward', 'forward'))}")
            return SweepAxis(text, name, "lambda_shift", _parse_values(spec, name),
                             target=head, muscle=tail)
    if name not in PARAM_DEFAULTS:
        raise ConfigError(f"sweep parameter {name!r} is unknown; valid: TARGET.MUSCLE "
                          f"(targets {valid_names(TARGET_NAMES)}), timing.KEY, or one of "
                          f"{valid_names(PARAM_DEFAULTS)}")
    default = PARAM_DEFAULTS[name]
    if isinstance(default, (str, bool)):  # a list of choices, e.g. formulation=corotational,linear
        values = tuple(check_param(name, v.strip(), "sweep") for v in spec.split(","))
        return SweepAxis(text, name, "param", values)
    if isinstance(default, tuple):
        raise ConfigError(f"sweep {name}: a vector parameter cannot be swept; set it in the "
                          "configuration file instead")
    values = _parse_values(spec, name)
    for v in values:
        check_param(name, v, "sweep")
    if isinstance(default, int):
        values = tuple(int(v) for v in values)
    return SweepAxis(text, name, "param", values)
