"""Study configuration: every model, timing, target and solver setting in one TOML file or dict.

A study file (every section and key optional; unknown keys are errors that list the valid ones)::

    sequence = "aka"          # V1-k-V2
    palate = true             # false: Figure 14, no palate
    k_target = "k_back"       # force the [k] target (default: k_front after [i], else k_back)
    speaker = "av_model.xml"  # a SPEECHart speaker file (default: the shipped tongue)
    targets_file = "av_targets.json"  # targets of `python -m tongue_ti.calibration --speaker`
                              # (default: the shipped targets, as fractions of rest λ for a
                              # speaker); paths relative to this file's folder

    [timing]                  # Table I, ms (Timing fields, or the short keys hold / trans / k_hold)
    trans = 40

    [targets.k_back]          # λ (mm) per muscle; muscles left out keep the shipped target's λ
    GGp = 30.5
    STY = 70.0

    [model]                   # ModelParams fields (physics), e.g.
    E_max_pa = 1.2e5
    F_sat_n = { GGp = 3.0 }   # or a list of 7 (GGp, GGa, HG, STY, SL, IL, VERT)

    [solver]                  # the numerical ModelParams fields (dt_s and the ones after it)
    dt_s = 5e-4
    cg_tol = 1e-3

    [sweep]                   # only used by `tongue-ti sweep` (see parse_sweep_axis)
    params = ["k_back.GGp=-4:4:9"]
    out = "aka_sweep.csv"     # the CSV, beside this file (what `tongue-ti sweep` writes here)

From Python: ``tongue_ti.simulate(**load_config("study.toml"))`` or ``Config`` directly.
:func:`config_from_result` turns a result's ``config`` dict back into a :class:`Config`, and
:meth:`Config.to_toml` writes a file this module reads again (the CLI saves one beside every
result).
"""
from __future__ import annotations

import functools
import itertools
import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

from .control import TARGET_NAMES, Timing
from .model import ModelParams
from .muscles import MUSCLES

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

TOP_LEVEL_KEYS = ("sequence", "palate", "k_target", "speaker", "targets_file")
SECTIONS = ("timing", "targets", "model", "solver", "sweep")
PARAM_DEFAULTS = {f.name: f.default for f in fields(ModelParams)}
# the numerical block of ModelParams: every field from dt_s on (time step, CG, Newton, limits)
SOLVER_KEYS = tuple(list(PARAM_DEFAULTS)[list(PARAM_DEFAULTS).index("dt_s"):])
MODEL_KEYS = tuple(k for k in PARAM_DEFAULTS if k not in SOLVER_KEYS)
TIMING_KEYS = tuple(f.name for f in fields(Timing))
TIMING_ALIASES = ("hold", "trans", "k_hold")
MAX_SWEEP_RUNS = 5000


class ConfigError(ValueError):
    """A configuration value or key a user can fix (the message says which and how)."""


def _valid(keys) -> str:
    return ", ".join(keys)


def _finite_number(value, name) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} = {value!r} must be a number")
    if not math.isfinite(value):
        raise ConfigError(f"{name} = {value!r} is not finite; give a finite number")
    return float(value)


def _check_param(name, value, where="model"):
    """A ModelParams value of the right type (finite numbers, integers, strings, 7 forces)."""
    default = PARAM_DEFAULTS[name]
    label = f"{where} {name}" if where.startswith("-") else f"[{where}] {name}"
    if isinstance(default, tuple):  # F_sat_n: a list of 7 or a {muscle: N} table
        if isinstance(value, dict):
            unknown = sorted(set(value) - set(MUSCLES))
            if unknown:
                raise ConfigError(f"{label}: unknown muscle(s) {unknown}; valid: {_valid(MUSCLES)}")
            merged = dict(zip(MUSCLES, default))
            merged.update({m: _finite_number(v, f"{label}.{m}") for m, v in value.items()})
            return tuple(merged[m] for m in MUSCLES)
        if not isinstance(value, (list, tuple)) or len(value) != len(MUSCLES):
            raise ConfigError(f"{label} needs {len(MUSCLES)} forces in N ({_valid(MUSCLES)}) "
                              f"or a table {{GGp = 2.8, ...}}, got {value!r}")
        return tuple(_finite_number(v, f"{label}[{k}]") for k, v in enumerate(value))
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
        number = _finite_number(value, label)
        if number != int(number):
            raise ConfigError(f"{label} = {value!r} must be a whole number")
        return int(number)
    return _finite_number(value, label)


def _check_keys(table, valid, where):
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table of key = value pairs, got {table!r}")
    for key in table:
        if key not in valid:
            raise ConfigError(f"unknown key {key!r} in {where}; valid: {_valid(valid)}")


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
    tongue_ti.speechart.SpeechartError
        When it is not a speaker model (a ``ValueError``; the message names the file and the
        field).
    """
    return _speaker_model(str(Path(path).resolve()))


@functools.lru_cache(maxsize=8)
def _speaker_model(path):
    from .model import TongueModel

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
        carries over as fractions of rest λ, :func:`tongue_ti.control.targets_for_rest`).
    targets_file : str or pathlib.Path, optional
        A targets file (default ``tongue_ti/data/targets.json``).

    Returns
    -------
    dict
        {target: {muscle: λ (mm)}}.
    """
    from .control import load_targets, targets_for_rest

    if speaker is None and targets_file is None:
        table = load_targets()
    else:
        from .model import TongueModel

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
        raise ConfigError(f"unknown target {name!r} in {where}; valid: {_valid(TARGET_NAMES)}")
    if isinstance(table, (list, tuple)):
        if len(table) != len(MUSCLES):
            raise ConfigError(f"{where}: λ needs {len(MUSCLES)} values ({_valid(MUSCLES)})")
        table = dict(zip(MUSCLES, table))
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table of muscle = λ (mm) pairs, got {table!r}")
    for key in table:
        if key not in MUSCLES:
            raise ConfigError(f"unknown muscle {key!r} in {where}; valid: {_valid(MUSCLES)}")
    full = dict((base or default_target_lambdas())[name])
    full.update({m: _finite_number(v, f"{where} {m}") for m, v in table.items()})
    return full


@dataclass(frozen=True)
class Config:
    """Everything a simulation can be given, in the paper's words and units.

    Build one from a study file with :meth:`from_file` (the layout of this module's
    docstring) or a dict with :meth:`from_dict`; :meth:`simulate_kwargs` gives the arguments
    of :func:`tongue_ti.simulate`.

    Attributes
    ----------
    sequence : str or None
        The V1-[k]-V2 sequence.
    palate : bool
        Tongue–palate contact on.
    k_target : str or None
        Force the [k] target ("k_front" or "k_back").
    speaker : str or None
        A SPEECHart speaker file (path).
    targets_file : str or None
        A targets file (``python -m tongue_ti.calibration``; path).
    timing : tongue_ti.control.Timing
        The durations (ms).
    targets : dict
        {name: {muscle: λ (mm)}}, full vectors overriding the shipped ones.
    params : dict
        :class:`tongue_ti.model.ModelParams` overrides (physics and solver).
    sweep : tuple of str
        The sweep axes (:func:`parse_sweep_axis`).
    sweep_out : str or None
        The sweep CSV's name, relative to the configuration file's folder.
    """

    sequence: str | None = None
    palate: bool = True
    k_target: str | None = None
    # a SPEECHart speaker file and a targets file (``python -m tongue_ti.calibration``), paths
    speaker: str | None = None
    targets_file: str | None = None
    timing: Timing = field(default_factory=Timing)
    targets: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    sweep: tuple = ()
    sweep_out: str | None = None

    # -- reading --------------------------------------------------------------------------
    @staticmethod
    def from_dict(doc: dict, source: str = "configuration", root=None) -> "Config":
        """Check a configuration document and build a Config.

        Parameters
        ----------
        doc : dict
            The TOML layout of this module's docstring.
        source : str
            Where it came from, for messages.
        root : pathlib.Path, optional
            Relative ``speaker`` and ``targets_file`` paths are relative to this folder.

        Returns
        -------
        Config

        Raises
        ------
        ConfigError
            For an unknown key (the message lists the valid ones), a key in the wrong section or
            a bad value.
        """
        _check_keys(doc, TOP_LEVEL_KEYS + SECTIONS, f"{source} (top level)")
        out = {}
        if "sequence" in doc:
            if not isinstance(doc["sequence"], str):
                raise ConfigError(f"sequence = {doc['sequence']!r} must be a string like 'aka'")
            out["sequence"] = doc["sequence"]
        if "palate" in doc:
            if not isinstance(doc["palate"], bool):
                raise ConfigError(f"palate = {doc['palate']!r} must be true or false")
            out["palate"] = doc["palate"]
        if "k_target" in doc:
            if doc["k_target"] not in ("k_front", "k_back"):
                raise ConfigError(f"k_target = {doc['k_target']!r}: allowed 'k_front', 'k_back'")
            out["k_target"] = doc["k_target"]
        for key in ("speaker", "targets_file"):
            if key in doc:
                if not isinstance(doc[key], str) or not doc[key]:
                    raise ConfigError(f"{key} = {doc[key]!r} of {source} must be a file path")
                where = Path(doc[key]) if root is None else root / doc[key]
                if where.is_dir():
                    raise ConfigError(f"{key} = {doc[key]!r} of {source}: {str(where)!r} is a "
                                      "directory; give the file itself"
                                      + (" (*_model.xml)" if key == "speaker" else ""))
                if not where.is_file():
                    raise ConfigError(f"{key} = {doc[key]!r} of {source}: file {str(where)!r} "
                                      "not found")
                out[key] = str(where)
        base_targets = default_target_lambdas(out.get("speaker"), out.get("targets_file"))
        timing = doc.get("timing", {})
        _check_keys(timing, TIMING_KEYS + TIMING_ALIASES, f"[timing] of {source}")
        out["timing"] = timing_from_dict(timing, "[timing]")
        targets = doc.get("targets", {})
        _check_keys(targets, TARGET_NAMES, f"[targets] of {source}")
        out["targets"] = {name: check_target_table(name, t, base=base_targets)
                          for name, t in targets.items()}
        params = {}
        for section, valid in (("model", MODEL_KEYS), ("solver", SOLVER_KEYS)):
            table = doc.get(section, {})
            other = "solver" if section == "model" else "model"
            for key in table if isinstance(table, dict) else ():
                if key in PARAM_DEFAULTS and key not in valid:
                    raise ConfigError(f"{key!r} belongs in [{other}], not [{section}] of {source}")
            _check_keys(table, valid, f"[{section}] of {source}")
            params.update({k: _check_param(k, v, section) for k, v in table.items()})
        out["params"] = check_params(params)
        sweep = doc.get("sweep", {})
        _check_keys(sweep, ("params", "out"), f"[sweep] of {source}")
        if "out" in sweep:
            if not isinstance(sweep["out"], str) or not sweep["out"].lower().endswith(".csv"):
                raise ConfigError(f"[sweep] out = {sweep['out']!r} of {source} must be a file "
                                  "name ending in .csv")
            out["sweep_out"] = sweep["out"]
        axes = sweep.get("params", [])
        if isinstance(axes, str):
            axes = [axes]
        if not all(isinstance(a, str) for a in axes):
            raise ConfigError("[sweep] params must be a list of strings like 'k_back.GGp=-4:4:9'")
        for a in axes:
            parse_sweep_axis(a)
        out["sweep"] = tuple(axes)
        return Config(**out)

    @staticmethod
    def from_file(path) -> "Config":
        """Read a study TOML file.

        Parameters
        ----------
        path : str or pathlib.Path
            The file; relative paths in it are relative to its folder.

        Returns
        -------
        Config

        Raises
        ------
        ConfigError
            For a missing file, bad TOML or a bad key or value.
        """
        path = Path(path)
        doc = _read_toml(path, "configuration file", "see the layout in tongue_ti.config's docstring")
        return Config.from_dict(doc, source=str(path), root=path.parent)

    # -- combining ------------------------------------------------------------------------
    def merged(self, *, sequence=None, palate=None, k_target=None, timing=None, targets=None,
               params=None, sweep=(), sweep_out=None, speaker=None, targets_file=None) -> "Config":
        """A copy with later settings (e.g. command-line options) on top.

        Parameters
        ----------
        sequence, palate, k_target : optional
            Replace this Config's when given.
        timing : dict, optional
            Timing keys (ms) over this Config's timing.
        targets : dict, optional
            {name: partial λ table (mm)} over this Config's targets.
        params : dict, optional
            ModelParams overrides over this Config's.
        sweep : sequence of str
            Sweep axes added to this Config's.
        sweep_out : str, optional
            The sweep CSV's name.
        speaker, targets_file : str or pathlib.Path, optional
            Paths.

        Returns
        -------
        Config
        """
        t = timing_from_dict(timing, "timing", base=self.timing) if timing else self.timing
        speaker = str(speaker) if speaker else self.speaker
        targets_file = str(targets_file) if targets_file else self.targets_file
        shipped = self.base_targets(speaker, targets_file)
        new_targets = dict(self.targets)
        for name, table in (targets or {}).items():
            base = dict(new_targets.get(name) or shipped.get(name, {}))
            base.update(table)
            new_targets[name] = check_target_table(name, base, base=shipped)
        new_params = check_params({**self.params, **(params or {})})
        return replace(self, sequence=sequence if sequence is not None else self.sequence,
                       palate=self.palate if palate is None else bool(palate),
                       k_target=k_target or self.k_target, timing=t, targets=new_targets,
                       params=new_params, sweep=tuple(self.sweep) + tuple(sweep),
                       sweep_out=sweep_out or self.sweep_out, speaker=speaker,
                       targets_file=targets_file)

    def base_targets(self, speaker=None, targets_file=None) -> dict:
        """The targets a target left out of ``targets`` takes.

        Parameters
        ----------
        speaker, targets_file : str or pathlib.Path, optional
            Default: this Config's.

        Returns
        -------
        dict
            {target: {muscle: λ (mm)}}: the shipped ones (or ``targets_file``'s) for the tongue of
            ``speaker``.
        """
        return default_target_lambdas(speaker or self.speaker, targets_file or self.targets_file)

    def model(self):
        """The tongue this configuration runs on: the speaker's TongueModel, or None (the default
        tongue).
        """
        return speaker_model(self.speaker) if self.speaker else None

    # -- using ----------------------------------------------------------------------------
    def simulate_kwargs(self) -> dict:
        """The keyword arguments of :func:`tongue_ti.simulate` for this configuration.

        Returns
        -------
        dict
            ``sequence`` (only when set), ``palate``, ``timing_ms``, ``k_target``, ``model``,
            ``targets`` and the ModelParams overrides.
        """
        kw = {}
        if self.sequence is not None:
            kw["sequence"] = self.sequence
        kw.update(palate=self.palate, timing_ms=self.timing)
        if self.k_target:
            kw["k_target"] = self.k_target
        if self.speaker:
            kw["model"] = self.model()
        if self.targets_file:
            kw["targets"] = {**self.base_targets(), **{n: dict(t) for n, t in self.targets.items()}}
        elif self.targets:
            kw["targets"] = {n: dict(t) for n, t in self.targets.items()}
        kw.update(self.params)
        return kw

    def to_dict(self) -> dict:
        """The configuration in the TOML layout: only what differs from the defaults, plus sequence
        and palate (paths made absolute).

        Returns
        -------
        dict
        """
        doc = {}
        if self.sequence is not None:
            doc["sequence"] = self.sequence
        doc["palate"] = self.palate
        if self.k_target:
            doc["k_target"] = self.k_target
        for key in ("speaker", "targets_file"):
            if getattr(self, key):
                doc[key] = str(Path(getattr(self, key)).resolve())
        doc["timing"] = asdict(self.timing)
        model = {k: list(v) if isinstance(v, tuple) else v
                 for k, v in self.params.items() if k in MODEL_KEYS}
        solver = {k: v for k, v in self.params.items() if k in SOLVER_KEYS}
        if model:
            doc["model"] = model
        if solver:
            doc["solver"] = solver
        if self.targets:
            doc["targets"] = {n: dict(t) for n, t in self.targets.items()}
        if self.sweep or self.sweep_out:
            doc["sweep"] = {"params": list(self.sweep)}
            if self.sweep_out:
                doc["sweep"]["out"] = self.sweep_out
        return doc

    def to_toml(self, header: str = "") -> str:
        """The configuration as TOML text, which :meth:`from_file` reads again.

        Parameters
        ----------
        header : str
            Each line becomes a ``#`` comment line above the document.

        Returns
        -------
        str
        """
        lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
        return "".join(line + "\n" for line in lines) + dumps_toml(self.to_dict())


def timing_from_dict(table, where="timing", base=None) -> Timing:
    """A Timing from a configuration table.

    Parameters
    ----------
    table : dict
        Timing fields or the short keys hold / trans / k_hold (ms).
    where : str
        The table's name, for messages.
    base : Timing, optional
        What the table changes (default Table I).

    Returns
    -------
    tongue_ti.control.Timing

    Raises
    ------
    ConfigError
        For an unknown key, a value that is not a finite number, or keys that conflict.
    """
    _check_keys(table, TIMING_KEYS + TIMING_ALIASES, where)
    values = {k: _finite_number(v, f"{where} {k}") for k, v in table.items()}
    try:  # on top of base, so that only the keys of this table can conflict with each other
        return Timing.from_any(values, base=base)
    except (ValueError, KeyError) as exc:
        raise ConfigError(exc.args[0] if exc.args else str(exc)) from None


def check_params(params: dict) -> dict:
    """ModelParams overrides, checked by ModelParams itself (kinds and ranges) and against the
    time step's range.

    Parameters
    ----------
    params : dict
        {field: value}.

    Returns
    -------
    dict
        The values converted to their fields' types.

    Raises
    ------
    ConfigError
        For an unknown field (the message lists the valid ones) or a bad value.
    """
    unknown = sorted(set(params) - set(PARAM_DEFAULTS))
    if unknown:
        raise ConfigError(f"unknown model parameter(s) {unknown}; valid: {_valid(PARAM_DEFAULTS)}")
    checked = {k: _check_param(k, v, "solver" if k in SOLVER_KEYS else "model")
               for k, v in params.items()}
    try:
        ModelParams(**checked)
        if "dt_s" in checked:
            from .simulate import check_dt

            check_dt(checked["dt_s"])
    except (ValueError, KeyError, TypeError) as exc:
        raise ConfigError(exc.args[0] if exc.args else str(exc)) from None
    return checked


def load_config(path) -> dict:
    """The keyword arguments of :func:`tongue_ti.simulate` from a study TOML file.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (the layout of this module's docstring).

    Returns
    -------
    dict
        ``tongue_ti.simulate(**load_config("study.toml"))`` runs it.

    Raises
    ------
    ConfigError
        For a missing file, bad TOML or a bad key or value.
    """
    return Config.from_file(path).simulate_kwargs()


def read_config(path) -> Config:
    """Read a study TOML file (the same as :meth:`Config.from_file`).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    Config
    """
    return Config.from_file(path)


def _read_toml(path: Path, what: str, hint: str) -> dict:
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
    doc = _read_toml(path, "target file", "write one 'GGp = 30.5' line per muscle")
    if "lambda_mm" in doc:
        _check_keys(doc, ("lambda_mm", "description"), str(path))
        doc = doc["lambda_mm"]
    return check_target_table(name, doc, where=str(path), base=base)


def validate_simulate_kwargs(kwargs: dict) -> None:
    """Every check :func:`tongue_ti.simulate` makes before it starts Taichi (sequence, timing,
    parameters, time step, target λ ranges), so that a bad input fails in well under a
    second.

    Parameters
    ----------
    kwargs : dict
        The arguments of :func:`tongue_ti.simulate`.

    Raises
    ------
    ConfigError, ValueError
        For the first bad input (the message names it).
    """
    from .control import parse_sequence, resolve_targets
    from .model import TongueModel
    from .simulate import check_dt

    kw = dict(kwargs)
    if "sequence" not in kw:
        raise ConfigError("no sequence given: name one, e.g. 'tongue-ti simulate aka', or set "
                          "sequence = \"aka\" in the configuration")
    seq = kw.pop("sequence")
    parse_sequence(seq, kw.pop("k_target", None))
    Timing.from_any(kw.pop("timing_ms", None))
    kw.pop("palate", None)
    targets = kw.pop("targets", None)
    dt = kw.pop("dt_s", None)
    model = kw.pop("model", None) or TongueModel.default()
    params = check_params(kw)
    model = model.with_params(**params)
    check_dt(model.params.dt_s if dt is None else dt)
    resolve_targets(targets, model.muscles.rest_lambda_mm())


def config_from_result(config: dict) -> Config:
    """The configuration of a run.

    Parameters
    ----------
    config : dict
        :attr:`tongue_ti.results.SimulationResult.config`, the effective settings of the run.

    Returns
    -------
    Config
        ``config_from_result(r.config).to_toml()`` is a study file that reruns it.
    """
    params = dict(config.get("params", {}))
    if "dt_s" in config:
        params["dt_s"] = config["dt_s"]  # the step actually used (simulate's dt_s wins)
    params = {k: tuple(v) if isinstance(v, list) else v for k, v in params.items()
              if k in PARAM_DEFAULTS}
    targets = {n: dict(zip(MUSCLES, map(float, lam))) if not isinstance(lam, dict) else dict(lam)
               for n, lam in config.get("targets", {}).items()}
    return Config(sequence=config.get("sequence"), palate=bool(config.get("palate", True)),
                  k_target=config.get("k_target"), speaker=config.get("speaker"),
                  timing=Timing(**config["timing_ms"]) if "timing_ms" in config else Timing(),
                  targets=targets, params=params)


# --------------------------------------------------------------------------------------------
# TOML writing (the standard library reads TOML but does not write it: tomli-w does)
# --------------------------------------------------------------------------------------------
def _toml_plain(value):
    """``value`` as the types tomli-w writes (numpy scalars become numbers, tuples lists);
    a non-finite number or another type is a ConfigError."""
    if isinstance(value, bool) or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ConfigError(f"cannot write the non-finite value {value!r}")
        return value
    if isinstance(value, (list, tuple)):
        return [_toml_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _toml_plain(v) for k, v in value.items()}
    if hasattr(value, "item"):  # numpy scalar
        return _toml_plain(value.item())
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

    return tomli_w.dumps(_toml_plain(doc))


# --------------------------------------------------------------------------------------------
# Sweep axes
# --------------------------------------------------------------------------------------------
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
                                  f"{_valid(TIMING_KEYS + TIMING_ALIASES)}")
            return SweepAxis(text, name, "timing", _parse_values(spec, name), muscle=tail)
        if head in ("model", "solver"):
            name = tail
        else:
            if head not in TARGET_NAMES:
                raise ConfigError(f"sweep {name}: unknown target {head!r}; valid: "
                                  f"{_valid(TARGET_NAMES)} (or timing.KEY, or a model parameter)")
            if tail in ("backward", "forward"):
                return SweepAxis(text, name, "balance_shift", _parse_values(spec, name),
                                 target=head, muscle=tail)
            if tail not in MUSCLES:
                raise ConfigError(f"sweep {name}: unknown muscle {tail!r}; valid: "
                                  f"{_valid(MUSCLES + ('backward', 'forward'))}")
            return SweepAxis(text, name, "lambda_shift", _parse_values(spec, name),
                             target=head, muscle=tail)
    if name not in PARAM_DEFAULTS:
        raise ConfigError(f"sweep parameter {name!r} is unknown; valid: TARGET.MUSCLE "
                          f"(targets {_valid(TARGET_NAMES)}), timing.KEY, or one of "
                          f"{_valid(PARAM_DEFAULTS)}")
    default = PARAM_DEFAULTS[name]
    if isinstance(default, (str, bool)):  # a list of choices, e.g. formulation=corotational,linear
        values = tuple(_check_param(name, v.strip(), "sweep") for v in spec.split(","))
        return SweepAxis(text, name, "param", values)
    if isinstance(default, tuple):
        raise ConfigError(f"sweep {name}: a vector parameter cannot be swept; set it in the "
                          "configuration file instead")
    values = _parse_values(spec, name)
    for v in values:
        _check_param(name, v, "sweep")
    if isinstance(default, int):
        values = tuple(int(v) for v in values)
    return SweepAxis(text, name, "param", values)


def sweep_runs(base: Config, axes) -> list:
    """The runs of a sweep: the Cartesian product of its axes applied to a base configuration.

    Every run is checked (λ ranges, time step, …) before anything runs.

    Parameters
    ----------
    base : Config
        The base configuration.
    axes : sequence of str or SweepAxis
        The axes.

    Returns
    -------
    list of tuple
        (axis values {column: value}, simulate keyword arguments) per run.

    Raises
    ------
    ConfigError
        For no axis, a repeated one, more than :data:`MAX_SWEEP_RUNS` runs, or a point whose
        run would be refused (the message names the point).
    """
    from .control import shifted_target

    axes = [a if isinstance(a, SweepAxis) else parse_sweep_axis(a) for a in axes]
    if not axes:
        raise ConfigError("no sweep parameter: give at least one --param, e.g. "
                          "--param k_back.GGp=-4:4:9")
    columns = [a.column for a in axes]
    if len(set(columns)) != len(columns):
        raise ConfigError(f"sweep parameters repeat a name: {columns}; give each once")
    n = math.prod(len(a.values) for a in axes)
    if n > MAX_SWEEP_RUNS:
        raise ConfigError(f"the sweep has {n} runs, more than {MAX_SWEEP_RUNS}; use fewer points")
    runs = []
    shipped = base.base_targets()  # the speaker's, when the base names one
    for combo in itertools.product(*(a.values for a in axes)):
        targets, params, timing = {}, {}, {}
        for axis, value in zip(axes, combo):
            if axis.kind in ("lambda_shift", "balance_shift"):
                table = dict(targets.get(axis.target) or base.targets.get(axis.target)
                             or shipped[axis.target])
                if axis.kind == "lambda_shift":
                    table[axis.muscle] += value
                else:
                    lam = shifted_target([table[m] for m in MUSCLES], value, axis.muscle)
                    table = dict(zip(MUSCLES, map(float, lam)))
                targets[axis.target] = table
            elif axis.kind == "timing":
                timing[axis.muscle] = value
            else:
                params[axis.name] = value
        cfg = base.merged(targets=targets, params=params, timing=timing)
        kw = cfg.simulate_kwargs()
        try:
            validate_simulate_kwargs(kw)
        except (ValueError, KeyError, TypeError) as exc:
            where = ", ".join(f"{c}={v:g}" if isinstance(v, float) else f"{c}={v}"
                              for c, v in zip(columns, combo))
            msg = exc.args[0] if exc.args else str(exc)
            raise ConfigError(f"sweep point {where}: {msg}; narrow the range") from None
        runs.append((dict(zip(columns, combo)), kw))
    return runs
