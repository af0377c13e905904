import os

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "on")
os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np
import pytest

import tongue_ti


@pytest.fixture(scope="session")
def taichi_session():
    """The test session's one Taichi program, shut down at the end.

    Restarting Taichi (``tongue_ti.reset()`` and ``init``) drops every compiled kernel: the next
    launch of the fused step kernel builds it again (its Python front end and the load of the
    machine code from the offline cache, ≈ 6 s on 2 cores), so a reset per test cost most of the
    suite's time.  The kernels work on NumPy arrays and hold no state between launches (no
    Taichi fields), so the tests share one program."""
    yield
    tongue_ti.reset()


@pytest.fixture(autouse=True)
def taichi_cpu_f64(taichi_session):
    """Each test runs in the session's float64 CPU runtime: started here when no earlier test
    started it, or when a test shut it down (tongue_ti.reset()) or left it with other settings
    (the kernels then come from the offline cache)."""
    try:
        tongue_ti.init(arch="cpu")
    except RuntimeError:  # a test left Taichi running with other settings (debug, another arch)
        tongue_ti.reset()
        tongue_ti.init(arch="cpu")
    yield


def structured_quads(nx, ny, corners=None, jitter=0.0, seed=0):
    """(nodes, quads, node_id) of an nx×ny quad mesh of a quadrilateral with the given corners
    (counter-clockwise: bottom-left, bottom-right, top-right, top-left; default unit square),
    interior nodes jittered by ``jitter`` of the cell size."""
    if corners is None:
        corners = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    corners = np.asarray(corners, float)
    s, t = np.meshgrid(np.linspace(0, 1, nx + 1), np.linspace(0, 1, ny + 1), indexing="ij")
    s, t = s.ravel(), t.ravel()
    nodes = ((1 - s) * (1 - t))[:, None] * corners[0] + (s * (1 - t))[:, None] * corners[1] \
        + (s * t)[:, None] * corners[2] + ((1 - s) * t)[:, None] * corners[3]
    if jitter:
        rng = np.random.default_rng(seed)
        interior = (s > 0) & (s < 1) & (t > 0) & (t < 1)
        h = min(np.ptp(corners[:, 0]) / nx, np.ptp(corners[:, 1]) / ny)
        nodes[interior] += rng.uniform(-jitter, jitter, (interior.sum(), 2)) * h

    def node_id(i, j):
        return i * (ny + 1) + j

    quads = np.array([[node_id(i, j), node_id(i + 1, j), node_id(i + 1, j + 1), node_id(i, j + 1)]
                      for i in range(nx) for j in range(ny)])
    return nodes, quads, node_id


def _python_default_warning_filters():
    """The warning filters of a plain ``python`` process (no -W, no PYTHONWARNINGS): what a
    ``tongue-ti`` process would show on stderr."""
    import warnings

    warnings.resetwarnings()
    warnings.simplefilter("default")
    for category in (ResourceWarning, ImportWarning, PendingDeprecationWarning,
                     DeprecationWarning):
        warnings.filterwarnings("ignore", category=category)
    warnings.filterwarnings("default", category=DeprecationWarning, module="__main__")


@pytest.fixture
def run_main(monkeypatch, capfd):
    """``run_main(*args, cwd=folder)``: the ``tongue-ti`` command in this process, as a
    ``subprocess.CompletedProcess`` (returncode, stdout, stderr).

    ``tongue_ti.cli.main(args)`` runs in ``cwd`` without TONGUE_TI_DEBUG, in the session's warm
    Taichi runtime (a ``tongue-ti`` process pays ≈ 3 s of start-up and the kernel's build).
    stdout and stderr are captured at the file descriptors (what Taichi's C++ side writes too);
    a warning that a process would print to stderr (Python's default filters) is appended to
    stderr as it would print it; SystemExit (argparse's errors and --help) gives the exit
    code.  What needs a process of its own (signals from outside, the interpreter's start-up,
    ``python -m tongue_ti.cli``) keeps one: tests/test_faults.py, tests/test_package.py and
    test_cli.py's end-to-end simulate."""
    import subprocess
    import warnings

    from tongue_ti import cli

    def run(*args, cwd, timeout=None):  # noqa: ARG001 - timeout: as run_cli's callers pass it
        argv = [str(a) for a in args]
        monkeypatch.chdir(cwd)
        monkeypatch.delenv("TONGUE_TI_DEBUG", raising=False)
        capfd.readouterr()
        with warnings.catch_warnings(record=True) as caught:
            _python_default_warning_filters()
            try:
                code = cli.main(argv)
            except SystemExit as exc:
                code = exc.code
        out, err = capfd.readouterr()
        if code is None:
            code = 0
        elif not isinstance(code, int):  # sys.exit("message"): printed, exit status 1
            err, code = err + f"{code}\n", 1
        err += "".join(warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line)
                       for w in caught)
        return subprocess.CompletedProcess(["tongue-ti", *argv], code, out, err)

    return run
