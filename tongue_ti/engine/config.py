"""Study configuration: every model, timing, target and solver setting in one TOML file or dict.

A study file (every section and key optional; unknown keys are errors that list the valid ones)::

    sequence = "aka"          # V1-k-V2
    palate = true             # false: Figure 14, no palate
    k_target = "k_back"       # force the [k] target (default: k_front after [i], else k_back)
    speaker = "av_model.xml"  # a SPEECHart speaker file (default: the shipped tongue)
    targets_file = "av_targets.json"  # targets of `python -m tongue_ti.studies.calibration --speaker`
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

    [motion]                  # jaw and hyoid as inputs (tongue_ti.engine.motion); each a number
    jaw_deg = { a = 6, k = 3 }  # held from the start, or a table per target (name, or V1 C V2);
    hyoid_mm = [0.0, -1.0]    # degrees about the condyle (+ opens), hyoid (dx, dy) mm; also
    ramp = "linear"           # lip_protrusion_mm, lip_rotation_deg (drawn); or "cosine"; or
                              # knots = [[t_s, jaw_deg, dx_mm, dy_mm], ...] instead

    [sweep]                   # only used by `tongue-ti sweep` (see parse_sweep_axis)
    params = ["k_back.GGp=-4:4:9"]
    out = "aka_sweep.csv"     # the CSV, beside this file (what `tongue-ti sweep` writes here)

From Python: ``tongue_ti.engine.simulate(**load_config("study.toml"))`` or ``Config`` directly.
:func:`config_from_result` turns a result's ``config`` dict back into a :class:`Config`, and
:meth:`Config.to_toml` writes a file this module reads again (the CLI saves one beside every
result).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

from ..model.control import TARGET_NAMES, Timing
from ..model.params import ModelParams, renamed_params
from ..model.muscles import MUSCLES
from .config_base import (MAX_SWEEP_RUNS, PARAM_DEFAULTS, TIMING_ALIASES,  # noqa: F401
                          TIMING_KEYS, ConfigError, check_keys, check_param, dumps_toml,
                          finite_number, read_toml, tomllib, valid_names)
from .sweep_axes import SWEEP_HELP, SweepAxis, parse_sweep_axis  # noqa: F401
from .config_targets import (check_target_table, default_target_lambdas,  # noqa: F401
                             read_target_file, speaker_model)

TOP_LEVEL_KEYS = ("sequence", "palate", "k_target", "speaker", "targets_file")
SECTIONS = ("timing", "targets", "model", "solver", "motion", "sweep")
# the numerical block of ModelParams: every field from dt_s on (time step, CG, Newton, limits)
SOLVER_KEYS = tuple(list(PARAM_DEFAULTS)[list(PARAM_DEFAULTS).index("dt_s"):])
MODEL_KEYS = tuple(k for k in PARAM_DEFAULTS if k not in SOLVER_KEYS)




@dataclass(frozen=True)
class Config:
    """Everything a simulation can be given, in the paper's words and units.

    Build one from a study file with :meth:`from_file` (the layout of this module's
    docstring) or a dict with :meth:`from_dict`; :meth:`simulate_kwargs` gives the arguments
    of :func:`tongue_ti.engine.simulate`.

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
        A targets file (``python -m tongue_ti.studies.calibration``; path).
    timing : tongue_ti.model.control.Timing
        The durations (ms).
    targets : dict
        {name: {muscle: λ (mm)}}, full vectors overriding the shipped ones.
    params : dict
        :class:`tongue_ti.model.ModelParams` overrides (physics and solver).
    sweep : tuple of str
        The sweep axes (:func:`parse_sweep_axis`).
    sweep_out : str or None
        The sweep CSV's name, relative to the configuration file's folder.
    motion : dict
        The ``[motion]`` table: jaw and hyoid inputs (:func:`tongue_ti.engine.motion.check_config_table`).
    """

    sequence: str | None = None
    palate: bool = True
    k_target: str | None = None
    # a SPEECHart speaker file and a targets file (``python -m tongue_ti.studies.calibration``), paths
    speaker: str | None = None
    targets_file: str | None = None
    timing: Timing = field(default_factory=Timing)
    targets: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    sweep: tuple = ()
    sweep_out: str | None = None
    motion: dict = field(default_factory=dict)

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
        check_keys(doc, TOP_LEVEL_KEYS + SECTIONS, f"{source} (top level)")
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
        check_keys(timing, TIMING_KEYS + TIMING_ALIASES, f"[timing] of {source}")
        out["timing"] = timing_from_dict(timing, "[timing]")
        targets = doc.get("targets", {})
        check_keys(targets, TARGET_NAMES, f"[targets] of {source}")
        out["targets"] = {name: check_target_table(name, t, base=base_targets)
                          for name, t in targets.items()}
        params = {}
        for section, valid in (("model", MODEL_KEYS), ("solver", SOLVER_KEYS)):
            table = doc.get(section, {})
            other = "solver" if section == "model" else "model"
            for key in table if isinstance(table, dict) else ():
                if key in PARAM_DEFAULTS and key not in valid:
                    raise ConfigError(f"{key!r} belongs in [{other}], not [{section}] of {source}")
            check_keys(table, valid, f"[{section}] of {source}")
            params.update({k: check_param(k, v, section) for k, v in table.items()})
        out["params"] = check_params(params)
        if "motion" in doc:
            from .motion import check_config_table

            out["motion"] = check_config_table(doc["motion"], f"[motion] of {source}")
        sweep = doc.get("sweep", {})
        check_keys(sweep, ("params", "out"), f"[sweep] of {source}")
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
        doc = read_toml(path, "configuration file", "see the layout in tongue_ti.engine.config's docstring")
        return Config.from_dict(doc, source=str(path), root=path.parent)

    # -- combining ------------------------------------------------------------------------
    def merged(self, *, sequence=None, palate=None, k_target=None, timing=None, targets=None,
               params=None, sweep=(), sweep_out=None, speaker=None, targets_file=None,
               motion=None) -> "Config":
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
        motion : dict, optional
            ``[motion]`` keys over this Config's (``knots`` replaces the per-target values and
            they replace ``knots``).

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
        new_motion = dict(self.motion)
        if motion:
            from .motion import MOTION_KEYS, check_config_table

            drop = (MOTION_KEYS if "knots" in motion
                    else ("knots",) if set(motion) & set(MOTION_KEYS) else ())
            kept = {k: v for k, v in new_motion.items() if k not in drop}
            new_motion = check_config_table({**kept, **motion})
        return replace(self, motion=new_motion, sequence=sequence if sequence is not None else self.sequence,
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
        """The keyword arguments of :func:`tongue_ti.engine.simulate` for this configuration.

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
        if self.motion:
            from .motion import config_kwargs

            kw.update(config_kwargs(self.motion))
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
        if self.motion:
            doc["motion"] = {k: dict(v) if isinstance(v, dict) else v for k, v in self.motion.items()}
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
    tongue_ti.model.control.Timing

    Raises
    ------
    ConfigError
        For an unknown key, a value that is not a finite number, or keys that conflict.
    """
    check_keys(table, TIMING_KEYS + TIMING_ALIASES, where)
    values = {k: finite_number(v, f"{where} {k}") for k, v in table.items()}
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
    params = renamed_params(params)
    unknown = sorted(set(params) - set(PARAM_DEFAULTS))
    if unknown:
        raise ConfigError(f"unknown model parameter(s) {unknown}; valid: {valid_names(PARAM_DEFAULTS)}")
    checked = {k: check_param(k, v, "solver" if k in SOLVER_KEYS else "model")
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
    """The keyword arguments of :func:`tongue_ti.engine.simulate` from a study TOML file.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (the layout of this module's docstring).

    Returns
    -------
    dict
        ``tongue_ti.engine.simulate(**load_config("study.toml"))`` runs it.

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


def validate_simulate_kwargs(kwargs: dict) -> None:
    """Every check :func:`tongue_ti.engine.simulate` makes before it starts Taichi (sequence, timing,
    parameters, time step, target λ ranges), so that a bad input fails in well under a
    second.

    Parameters
    ----------
    kwargs : dict
        The arguments of :func:`tongue_ti.engine.simulate`.

    Raises
    ------
    ConfigError, ValueError
        For the first bad input (the message names it).
    """
    from ..model.control import parse_sequence, resolve_targets
    from ..model.params import TongueModel
    from .simulate import check_dt

    kw = dict(kwargs)
    if "sequence" not in kw:
        raise ConfigError("no sequence given: name one, e.g. 'tongue-ti simulate aka', or set "
                          "sequence = \"aka\" in the configuration")
    seq = kw.pop("sequence")
    parse_sequence(seq, kw.pop("k_target", None))
    Timing.from_any(kw.pop("timing_ms", None))
    kw.pop("palate", None)
    from .motion import MOTION_KEYS
    from .simulate import RunSpec, motion_of

    motion = {k: kw.pop(k) for k in (*MOTION_KEYS, "motion_knots", "motion_ramp") if k in kw}
    if motion:
        try:
            motion_of(RunSpec(seq, **motion), parse_sequence(seq, kwargs.get("k_target")),
                      Timing.from_any(kwargs.get("timing_ms")).knots_s())
        except (ValueError, KeyError, TypeError) as exc:
            raise ConfigError(exc.args[0] if exc.args else str(exc)) from None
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
        :attr:`tongue_ti.engine.results.SimulationResult.config`, the effective settings of the run.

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
    motion = {}
    if config.get("motion"):
        from .motion import config_table_of_result

        motion = config_table_of_result(config["motion"])
    return Config(sequence=config.get("sequence"), palate=bool(config.get("palate", True)),
                  k_target=config.get("k_target"), speaker=config.get("speaker"),
                  timing=Timing(**config["timing_ms"]) if "timing_ms" in config else Timing(),
                  targets=targets, params=params, motion=motion)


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
    from ..model.control import shifted_target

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
