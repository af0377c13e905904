"""The command-line options turned into a study configuration: ``--config`` first, then
``--timing``, ``--set``, ``--target``, ``--dt-ms``, ``--speaker``, ``--targets``, ``--jaw-deg``,
``--hyoid-mm``, ``--motion-ramp`` on top, each checked with a message that names the option and
the fix."""
from __future__ import annotations

import math
from pathlib import Path

from ..engine.config import TIMING_ALIASES, TIMING_KEYS, Config, ConfigError, check_param, read_target_file
from ..engine.simulate import DT_RANGE_S


def parse_pairs(text, option, example):
    pairs = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ConfigError(f"{option} {text!r}: expected KEY=VALUE pairs separated by commas, "
                              f"e.g. {example}")
        if key.strip() in pairs:
            raise ConfigError(f"{option} {text!r}: {key.strip()} is given twice; give it once")
        pairs[key.strip()] = value.strip()
    return pairs


def timing_option(text):
    if not text:
        return {}
    out = {}
    valid = TIMING_ALIASES + TIMING_KEYS
    for key, value in parse_pairs(text, "--timing", "hold=150,trans=30").items():
        if key not in valid:
            raise ConfigError(f"--timing: unknown key {key!r}; valid: {', '.join(valid)}")
        try:
            number = float(value)
        except ValueError:
            raise ConfigError(f"--timing {key}={value!r}: not a number of ms") from None
        if not math.isfinite(number) or number < 0:
            raise ConfigError(f"--timing {key}={value}: give a finite duration >= 0 ms")
        out[key] = number
    from ..model.control import TIMING_ALIASES as SETS

    for short, names in SETS.items():  # e.g. hold=100 with v1_hold_ms=200: which one is meant?
        for name in names:
            if short in out and name in out and out[short] != out[name]:
                raise ConfigError(f"--timing {text!r}: {short}={out[short]:g} sets {name} and "
                                  f"{name}={out[name]:g} contradicts it; give one of them")
    return out


def set_option(items):
    from ..engine.config import PARAM_DEFAULTS

    params = {}
    for item in items:
        name, sep, value = (s.strip() for s in item.partition("="))
        if not sep or not name:
            raise ConfigError(f"--set {item!r}: expected NAME=VALUE, e.g. --set E_max_pa=1.2e5")
        if name not in PARAM_DEFAULTS:
            raise ConfigError(f"--set: unknown model parameter {name!r}; valid: "
                              + ", ".join(PARAM_DEFAULTS))
        if name in params:
            raise ConfigError(f"--set {name}= is given twice; give it once")
        default = PARAM_DEFAULTS[name]
        if isinstance(default, (str, bool)):  # booleans as true/false
            parsed = value
        else:
            try:
                parsed = [float(v) for v in value.split(",")] if isinstance(default, tuple) \
                    else float(value)
            except ValueError:
                raise ConfigError(f"--set {name}={value!r}: not a number") from None
        params[name] = check_param(name, parsed, "--set")
    return params


def target_options(items, base=None):
    targets, seen = {}, {}
    for item in items:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise ConfigError(f"--target {item!r}: expected NAME=FILE.toml, e.g. "
                              "--target k_back=my_k.toml")
        if name in targets:
            raise ConfigError(f"--target {name}= is given twice ({seen[name]!r} and {path!r}); "
                              "put the target's λ in one file")
        targets[name] = read_target_file(path, name, base=base)
        seen[name] = path
    return targets


def motion_option(items, option, pair):
    """``--jaw-deg`` / ``--hyoid-mm`` items: one bare value (held from the start) or
    TARGET=VALUE items (one target each), as a ``[motion]`` value."""
    def value(text, item):
        parts = text.split(",")
        try:
            numbers = [float(v) for v in parts]
        except ValueError:
            numbers = None
        if numbers is None or len(numbers) != (2 if pair else 1) or not all(map(math.isfinite,
                                                                               numbers)):
            raise ConfigError(f"{option} {item!r}: expected " + ("DX,DY (two numbers of mm)"
                              if pair else "a number of degrees") + ", e.g. " + (
                              f"{option} 0,-2 or {option} a=0,-2" if pair
                              else f"{option} 5 or {option} a=5"))
        return numbers if pair else numbers[0]

    bare = [i for i in items if "=" not in i]
    if bare and (len(bare) > 1 or len(items) > 1):
        raise ConfigError(f"{option}: give one value held from the start, or TARGET=VALUE per "
                          f"target, not both nor twice ({' '.join(items)})")
    if bare:
        return value(bare[0], bare[0])
    out = {}
    for item in items:
        name, _, text = (s.strip() for s in item.partition("="))
        if not name or name in out:
            raise ConfigError(f"{option} {item!r}: " + ("name the target, e.g. a=5" if not name
                              else f"{name} is given twice; give it once"))
        out[name] = value(text, item)
    return out


def motion_options(args) -> dict:
    """The ``[motion]`` keys of --jaw-deg, --hyoid-mm and --motion-ramp."""
    out = {}
    for option, key, pair in (("--jaw-deg", "jaw_deg", False), ("--hyoid-mm", "hyoid_mm", True)):
        items = getattr(args, key, None) or []
        if items:
            out[key] = motion_option(items, option, pair)
    if getattr(args, "motion_ramp", None):
        out["ramp"] = args.motion_ramp
    return out


def build_config(args) -> Config:
    """The study configuration: the --config file, then the command-line options on top."""
    base = Config.from_file(args.config) if args.config else Config()
    speaker, targets_file = getattr(args, "speaker", None), getattr(args, "targets", None)
    if speaker is not None:
        from ..engine.config import speaker_model

        if Path(speaker).is_dir():
            models = sorted(p.name for p in Path(speaker).glob("*_model.xml"))
            raise ConfigError(f"--speaker {speaker!r} is a directory; give the speaker's model "
                              "file itself (*_model.xml)"
                              + (f", e.g. one of {', '.join(models[:5])} in it" if models else
                                 "; it holds no *_model.xml file"))
        if not Path(speaker).is_file():
            raise ConfigError(f"--speaker {speaker!r}: file not found; give a SPEECHart model "
                              "file (*_model.xml, e.g. av_model.xml of the SPEECHart demo speakers)")
        speaker_model(speaker)  # a file that is not a speaker model fails here, naming the field
    if targets_file is not None:
        from ..model.control import target_document

        target_document(targets_file)  # names the file and what is wrong with it
    if speaker or targets_file:
        base = base.merged(speaker=speaker, targets_file=targets_file)
    params = set_option(args.set)
    if args.dt_ms is not None:
        lo, hi = (1e3 * x for x in DT_RANGE_S)
        if not lo <= args.dt_ms <= hi:
            raise ConfigError(f"--dt-ms {args.dt_ms:g} is outside the range the integrator "
                              f"handles: {lo:g}–{hi:g} ms")
        if "dt_s" in params and params["dt_s"] != args.dt_ms * 1e-3:
            raise ConfigError(f"--dt-ms {args.dt_ms:g} and --set dt_s={params['dt_s']:g} give "
                              "two time steps; give one of them")
        params["dt_s"] = args.dt_ms * 1e-3
    return base.merged(sequence=getattr(args, "sequence", None), palate=args.palate,
                       k_target=args.k_target, timing=timing_option(args.timing),
                       targets=target_options(args.target, base.base_targets()),
                       params=params, motion=motion_options(args))
