"""The one guarded place that starts Taichi.

``tongue_ti.init(arch="cpu")`` starts the Taichi runtime in float64 with its banners silenced and
its offline kernel cache in a per-user folder (``$XDG_CACHE_HOME/tongue_ti/taichi``, else
``~/.cache/tongue_ti/taichi``).  Calling it again with the same settings does nothing; with
different settings it raises, because restarting Taichi invalidates every live field.
"""
from __future__ import annotations

import ast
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
    ("notebooks/x"), or beside it ("../speakers/x.xml"), or in the user's cache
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


# Taichi's own functions that init() replaced with faster ones of the same result (tests).
TAICHI_ORIGINALS: dict = {}


def _line_pairs(code, hint):
    """The source line and its marker line as Taichi 1.7 prints them in an error message, without
    its wrapping at 80 columns (textwrap: the formatting's whole cost)."""
    code = code.rstrip()
    if not code.strip():
        return "\n\n"
    hint = hint.rstrip()
    return code + "\n" + hint + "\n" if hint else ""


def _source_position(ctx, node):
    """Taichi 1.7's ``ASTTransformerContext.get_pos_info``: the node's file, line and function,
    then its source lines with ``^`` under the node."""
    msg = f'File "{ctx.file}", line {node.lineno + ctx.lineno_offset}, in {ctx.func.func.__name__}:\n'
    col_offset = ctx.indent + node.col_offset
    end_col_offset = ctx.indent + node.end_col_offset
    src = ctx.src
    if node.lineno == node.end_lineno:
        return msg + _line_pairs(src[node.lineno - 1],
                                 " " * col_offset + "^" * (end_col_offset - col_offset))
    if isinstance(node, (ast.For, ast.While, ast.FunctionDef, ast.If)):
        end_lineno = max(node.body[0].lineno - 1, node.lineno)
    else:
        end_lineno = node.end_lineno
    for i in range(node.lineno - 1, end_lineno):
        line = src[i]
        last = len(line)
        while last > 0 and (line[last - 1].isspace() or not line[last - 1].isprintable()):
            last -= 1
        first = 0
        while first < len(line) and (line[first].isspace() or not line[first].isprintable()):
            first += 1
        if i == node.lineno - 1:
            hint = " " * col_offset + "^" * (last - col_offset)
        elif i == node.end_lineno - 1:
            hint = " " * first + "^" * (end_col_offset - first)
        elif first < last:
            hint = " " * first + "^" * (last - first)
        else:
            hint = ""
        msg += _line_pairs(line, hint)
    return msg


def _cheap_source_positions():
    """Make Taichi's front end format source positions cheaply.

    Taichi 1.7's AST transformer formats the position of every node it visits (file, line, and
    the source line with a ``^^^`` marker under the node, both wrapped at 80 columns by
    ``textwrap``) for its error messages, eagerly: 40,000 times for the fused step kernel —
    about half of the front end's time in a warm start.  :func:`_source_position` gives the
    same text without the wrapping (a long line stays one line).  The text is no part of the
    offline cache's key (only of error messages), so the compiled kernels are the same.  A
    Taichi without that method is left as it is."""
    try:
        from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext
    except ImportError:  # pragma: no cover - another Taichi
        return
    current = getattr(ASTTransformerContext, "get_pos_info", None)
    if current is None or current is _source_position:
        return
    TAICHI_ORIGINALS["get_pos_info"] = current
    ASTTransformerContext.get_pos_info = _source_position


def _memoized_source_lines():
    """Make Taichi read each Taichi function's source once a process.

    Taichi 1.7 reads a ``@ti.func``'s source again (``inspect.getsourcelines``: the module's
    lines searched for the block) at every call site it inlines, 188 times for the fused step
    kernel.  The source of a loaded function does not change, so the first answer serves."""
    try:
        from taichi.lang import kernel_impl
    except ImportError:  # pragma: no cover - another Taichi
        return
    original = getattr(kernel_impl, "getsourcelines", None)
    if original is None or getattr(original, "_tongue_ti_memo", False):
        return
    TAICHI_ORIGINALS["getsourcelines"] = original
    import weakref

    memo = weakref.WeakKeyDictionary()

    def getsourcelines(obj):
        try:
            lines, start = memo[obj]
        except (KeyError, TypeError):
            lines, start = original(obj)
            try:
                memo[obj] = (list(lines), start)
            except TypeError:  # pragma: no cover - not weakly referable
                pass
        return list(lines), start

    getsourcelines._tongue_ti_memo = True
    kernel_impl.getsourcelines = getsourcelines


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
    _cheap_source_positions()
    _memoized_source_lines()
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
