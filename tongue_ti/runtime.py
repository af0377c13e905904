"""The one guarded place that starts Taichi.

``tongue_ti.init(arch="cpu")`` starts the Taichi runtime in float64 with its banners silenced and
its offline kernel cache in a per-user folder (``$XDG_CACHE_HOME/tongue_ti/taichi``, else
``~/.cache/tongue_ti/taichi``).  Calling it again with the same settings does nothing; with
different settings it raises, because restarting Taichi invalidates every live field.
"""
from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

_state: dict = {"initialized": False, "arch": None, "options": None}

# Set before taichi is first imported (importing it prints a banner and checks for updates).
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "on")


PACKAGE_DIR = Path(__file__).resolve().parent  # tongue_ti/: its data/ and templates/
DATA_DIR = PACKAGE_DIR / "data"


def cache_dir() -> Path:
    """The folder of Taichi's offline kernel cache: ``$XDG_CACHE_HOME/tongue_ti/taichi``, else
    ``~/.cache/tongue_ti/taichi``.
    """
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tongue_ti" / "taichi"


# Taichi's offline cache takes ticache.lock for the moment it reads or writes its index; a process
# killed meanwhile leaves the lock behind, and from then on every process warns on stderr and
# recompiles the kernel (≈ 20 s) without caching it.  A lock older than this cannot be a live one.
STALE_CACHE_LOCK_S = 600.0


def display_path(path) -> str:
    """A path as a page may show it, without the machine's folders: relative to the repository
    ("notebooks/x"), or beside it ("../shared/speechart/x.xml"), or in the user's cache
    ("<cache>/speaker_targets/x.json", the package's cache folder), or in the home folder ("~/x"); else its name only."""
    p = Path(path).expanduser().absolute()
    repo = PACKAGE_DIR.parent
    for base, shown in ((cache_dir().parent, "<cache>"), (repo, "."), (repo.parent, ".."),
                        (Path.home(), "~")):
        try:
            rel = p.relative_to(Path(base).absolute())
        except ValueError:
            continue
        return os.path.join(shown, str(rel)) if str(rel) != "." else shown
    return p.name


def clear_stale_cache_lock(path, max_age_s=STALE_CACHE_LOCK_S) -> bool:
    """Remove a lock file that a killed process left in Taichi's kernel cache.

    Parameters
    ----------
    path : str or pathlib.Path
        The cache folder (:func:`cache_dir`).
    max_age_s : float
        A ``ticache.lock`` older than this (s) is removed.

    Returns
    -------
    bool
        Whether a lock was removed.
    """
    import time

    lock = Path(path) / "ticache.lock"
    try:
        if time.time() - lock.stat().st_mtime > max_age_s:
            lock.unlink()
            return True
    except OSError:  # no lock, or another process removed it first
        pass
    return False


def init(arch: str = "cpu", *, debug: bool = False, offline_cache: bool = True, **kwargs):
    """Start Taichi for tongue_ti, in float64, its banners silenced.

    The first simulation calls it with the defaults when nobody did.  Calling it again with the
    same settings does nothing.

    Parameters
    ----------
    arch : {"cpu", "gpu"}
        "gpu" is CUDA, Vulkan or Metal, whichever Taichi finds.
    debug : bool
        Taichi's debug mode (bounds checks; slow).
    offline_cache : bool
        Keep compiled kernels in :func:`cache_dir` (a fresh process then starts in seconds,
        not the ≈ 20 s of compiling).
    **kwargs
        Passed on to ``taichi.init``.

    Returns
    -------
    taichi arch
        The arch Taichi actually uses.

    Raises
    ------
    ValueError
        For another ``arch``.
    RuntimeError
        When Taichi already runs with other settings: restarting it would invalidate every
        live simulator (call :func:`reset` first).
    """
    import taichi as ti

    if arch not in ("cpu", "gpu"):
        raise ValueError(f"arch={arch!r}: allowed values are 'cpu' and 'gpu'")
    options = dict(debug=debug, offline_cache=offline_cache, **kwargs)
    if _state["initialized"]:
        if _state["arch"] == arch and _state["options"] == options:
            return _state["ti_arch"]
        raise RuntimeError(
            f"tongue_ti.init already ran with arch={_state['arch']!r}, {_state['options']}; "
            "restarting Taichi would invalidate live simulators (call tongue_ti.reset() first)"
        )
    path = cache_dir()
    path.mkdir(parents=True, exist_ok=True)
    if offline_cache:
        clear_stale_cache_lock(path)
    ti_arch = ti.cpu if arch == "cpu" else ti.gpu
    extra = dict(kwargs)
    if "TI_LOG_LEVEL" not in os.environ:  # an explicit environment setting wins
        extra.setdefault("log_level", ti.WARN)
    # Taichi's own IR optimiser (CSE, store forwarding, dead-store elimination) takes ≈ 36 of
    # the ≈ 39 s that compiling the fused step kernel costs, and LLVM -O3 does the same work
    # afterwards: without it the kernel compiles in ≈ 4 s and runs as fast (benchmarks (a), (b)).
    extra.setdefault("advanced_optimization", False)
    with contextlib.redirect_stdout(io.StringIO()):
        ti.init(arch=ti_arch, default_fp=ti.f64, default_ip=ti.i32, debug=debug,
                offline_cache=offline_cache, offline_cache_file_path=str(path), **extra)
    _state.update(initialized=True, arch=arch, options=options, ti_arch=ti.lang.impl.current_cfg().arch)
    return _state["ti_arch"]


def ensure_init():
    """Start Taichi on the CPU with the defaults unless :func:`init` already ran."""
    if not _state["initialized"]:
        init("cpu")


def reset():
    """Shut Taichi down; its fields and every simulator become invalid, and the next use starts it
    again.
    """
    if _state["initialized"]:
        import taichi as ti

        ti.reset()
    _state.update(initialized=False, arch=None, options=None)


def is_initialized() -> bool:
    """Whether Taichi is running (:func:`init` ran and :func:`reset` did not follow)."""
    return _state["initialized"]
