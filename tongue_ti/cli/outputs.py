"""The files a command writes, checked before anything runs: suffixes, folders that exist and
are writable, outputs that would collide, and the names of the effective configuration beside
each result (``<name>.config.toml``) and of a partial result (``<name>.partial.<suffix>``)."""
from __future__ import annotations

import os
from pathlib import Path

from ..engine.config import Config, ConfigError, config_from_result

PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")
ANIMATION_SUFFIXES = (".gif", ".html", ".htm")
# a file the CLI writes beyond this size needs --allow-large-output (estimated before the run)
MAX_OUTPUT_BYTES = 100 * 2 ** 20
EMA_ROW_BYTES = 9 * 19  # time + 4 sensors x (x, y) as exact float text


def check_file_output(path, suffixes, option):
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        raise ConfigError(f"{option} {str(path)!r}: the file name must end in "
                          f"{' or '.join(suffixes)}")
    check_folder(path.parent, option, path)
    if path.is_dir():
        raise ConfigError(f"{option} {str(path)!r} is a directory; give a file name")
    return path


def check_folder(folder, option, path):
    folder = Path(folder) if str(folder) else Path(".")
    if not folder.is_dir():
        raise ConfigError(f"{option} {str(path)!r}: directory {str(folder)!r} does not exist; "
                          "create it first")
    if not os.access(folder, os.W_OK):
        raise ConfigError(f"{option} {str(path)!r}: directory {str(folder)!r} is not writable")


def check_dir_output(path, option):
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{option} {str(path)!r} exists and is not a directory")
    existing = next((p for p in [path, *path.parents] if p.exists()), Path("."))
    if not existing.is_dir():
        raise ConfigError(f"{option} {str(path)!r}: {str(existing)!r} is a file, not a directory")
    if not os.access(existing, os.W_OK):
        raise ConfigError(f"{option} {str(path)!r}: {str(existing)!r} is not writable")
    return path


def check_collisions(files, folders=()):
    """Refuse, before the run, outputs that would collide: ``files`` [(option, path, shared)]
    (``shared``: a configuration file several outputs may write, with the same text),
    ``folders`` [(option, path)] the command creates or fills.  Two outputs on one path, a
    directory where a file goes, or a file output used as another's folder are ConfigErrors."""
    seen = {}
    for option, path, shared in files:
        key = os.path.abspath(path)
        if key in seen and not (shared and seen[key][1]):
            raise ConfigError(f"{option} and {seen[key][0]} would both write {str(path)!r}; "
                              "give them different names")
        seen.setdefault(key, (option, shared))
        if Path(path).is_dir():
            raise ConfigError(f"{option}: {str(path)!r}, an output of this run, is a directory; "
                              "remove it or choose another name")
    dirs = {os.path.abspath(p): o for o, p in folders}
    for key, (option, _) in seen.items():
        if key in dirs:
            raise ConfigError(f"{dirs[key]} {key!r} is also the file {option} writes; give "
                              "them different names")
        inside = next((k for k in [*seen, *dirs] if k.startswith(key + os.sep)), None)
        if inside is not None:
            other = dirs.get(inside) or seen[inside][0]
            raise ConfigError(f"{option} writes the file {key!r}, which {other} needs as a "
                              "directory; give them different names")
    return seen


def config_header(argv, sequence, command="simulate"):
    from ..version import __version__

    cmd = "tongue-ti " + " ".join(argv) if argv is not None else "tongue-ti"
    return (f"Effective configuration of a tongue_ti {__version__} run of [{sequence}].\n"
            f"Written by: {cmd}\n"
            f"Run it again: tongue-ti {command} --config THIS_FILE")


def effective_config(result) -> Config:
    from dataclasses import replace

    from ..model.control import parse_sequence

    cfg = config_from_result(result.config)
    if cfg.k_target == parse_sequence(cfg.sequence).consonant_target:
        cfg = replace(cfg, k_target=None)  # the default: keep the file reusable for other V1
    return cfg


def config_path(path: Path) -> Path:
    return path.with_name(path.stem + ".config.toml")


def partial_path(path: Path) -> Path:
    """r.npz -> r.partial.npz: the mark of a file that holds the records before a failure."""
    return path.with_name(f"{path.stem}.partial{path.suffix}")
