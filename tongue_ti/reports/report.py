"""Executed-notebook reports: ``python -m tongue_ti.reports.report`` (what ``make report`` runs).

Each :class:`ReportSpec` in :data:`REPORTS` names a notebook of the repository's ``notebooks/``
folder and the parameters it runs with. :func:`run_reports` executes them with papermill, writes
one self-contained HTML page per report (code cells collapsed, figures first), a PNG thumbnail,
``index.html`` and, when notebooks wrote claims, ``claims.html``.

Adding a report is one line in :data:`REPORTS`; one notebook may appear several times with
different parameters (and names), e.g.
``ReportSpec("fig06_aka", "fig06_09_vcv.ipynb", {"sequence": "aka"}, "Figure 6 — [aka]")``.

Every notebook receives ``claims_dir`` (absolute path; write ``<claims_dir>/<name>.claims.json``
there with :func:`tongue_ti.paper.claims.claims_to_json`), ``report_name`` and, in quick mode,
``quick=True`` plus the spec's ``quick_parameters``.  The pages show no local path
(:func:`tongue_ti.reports.pages.scrub_paths`).  A full run into the repository's ``reports/``
also writes the claims page's headline into the README (between its
``<!-- claims-headline -->`` markers).
"""
from __future__ import annotations

import argparse
import contextlib
import datetime as _dt
import json
import os
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

from ..runtime import PACKAGE_DIR
# the pages (HTML of a notebook, thumbnail, index); write_index stays importable from here
from .pages import first_png, write_html, write_index, write_thumbnail  # noqa: F401

__all__ = ["ReportSpec", "ReportResult", "RunSummary", "REPORTS", "NOTEBOOKS_DIR",
           "select_reports", "build_reports", "run_reports", "main"]

NOTEBOOKS_DIR = PACKAGE_DIR.parent / "notebooks"
KERNEL_NAME = "python3"
NOTEBOOK_ENV = {
    "MPLBACKEND": "Agg",
    "ENABLE_TAICHI_HEADER_PRINT": "0",
    "TI_SKIP_VERSION_CHECK": "on",
    "TI_LOG_LEVEL": "warn",
}


@dataclass(frozen=True)
class ReportSpec:
    """One report of :data:`REPORTS`.

    Attributes
    ----------
    name : str
        The file stem of its page, unique ("fig06_aka").
    notebook : str
        The notebook, a file of the notebooks folder.
    parameters : dict
        Injected by papermill.
    title : str
        Its title on the index page.
    quick_parameters : dict
        Merged over ``parameters`` in quick mode.
    """

    name: str
    notebook: str
    parameters: dict = field(default_factory=dict)
    title: str = ""
    quick_parameters: dict = field(default_factory=dict)

    def effective_parameters(self, quick: bool) -> dict:
        """The parameters shown and injected (without the run's ``claims_dir``).

        Parameters
        ----------
        quick : bool
            Quick mode: ``quick_parameters`` over ``parameters``, and ``quick=True``.

        Returns
        -------
        dict
        """
        p = dict(self.parameters)
        if quick:
            p.update(self.quick_parameters)
            p["quick"] = True
        return p


# the SPEECHart speakers found by tongue_ti.studies.speakers.speaker_dir(), a page each
SPEAKER_REPORTS = ("av", "cs", "f1", "m1", "ypm")

# The registry: one line per report.
REPORTS: list[ReportSpec] = [
    ReportSpec("fig01", "fig01_mesh.ipynb", {}, "Figure 1 — mesh and vocal tract", {}),
    ReportSpec("fig02", "fig02_muscles.ipynb", {}, "Figure 2 — muscles and macro-fibres", {}),
    ReportSpec("fig03", "fig03_muscle_actions.ipynb", {}, "Figure 3 — each muscle alone", {}),
    ReportSpec("fig04_05", "fig04_05_targets.ipynb", {}, "Figures 4–5 — vowel and [k] targets", {}),
    ReportSpec("table1", "table1_timing.ipynb", {}, "Table I — command timing", {}),
    ReportSpec("fig06_aka", "fig06_09_vcv.ipynb", {"sequence": "aka", "animation": True},
               "Figure 6 — [aka] (with animation)", {}),
    ReportSpec("fig07_uku", "fig06_09_vcv.ipynb", {"sequence": "uku"}, "Figure 7 — [uku]", {}),
    ReportSpec("fig08_iki", "fig06_09_vcv.ipynb", {"sequence": "iki"}, "Figure 8 — [iki]", {}),
    ReportSpec("fig09_ika", "fig06_09_vcv.ipynb", {"sequence": "ika"}, "Figure 9 — [ika]", {}),
    ReportSpec("fig10", "fig10_all_sequences.ipynb", {}, "Figure 10 — node 3 in all nine sequences", {}),
    ReportSpec("fig11", "fig11_closure_vs_target.ipynb", {}, "Figure 11 — closure onset vs. virtual target", {}),
    ReportSpec("fig12_aka", "fig12_13_reversal.ipynb", {"sequence": "aka"},
               "Figure 12 — [aka] loop reversal by target shift", {"n_shifts": 3}),
    ReportSpec("fig13_iki", "fig12_13_reversal.ipynb", {"sequence": "iki"},
               "Figure 13 — [iki] loop reversal by target shift", {"n_shifts": 3}),
    ReportSpec("fig14", "fig14_no_palate.ipynb", {}, "Figure 14 — [aka] with and without palate", {}),
    ReportSpec("sensitivity", "sensitivity.ipynb", {},
               "Sensitivity — claims over mass and damping", {}),
    # beyond the paper: one page per SPEECHart speaker (speakers.speaker_dir(); a
    # page says so when the file is absent), quick mode runs the first one only, then the summary
    *[ReportSpec(f"speaker_{name}", "speaker.ipynb", {"speaker": name},
                 f"Speaker {name} — targets and Figures 6–9", {} if k == 0 else {"skip": True})
      for k, name in enumerate(SPEAKER_REPORTS)],
    ReportSpec("speakers", "speakers.ipynb", {},
               "Speakers — the [k] loops across five anatomies (beyond the paper)", {}),
    ReportSpec("stability", "stability.ipynb", {},
               "Stability maps — node 3's slide and loop around the [k] targets", {}),
    # last: summarises the claims the reports above wrote
    ReportSpec("claims", "claims.ipynb", {}, "Paper claims — summary table", {}),
]


@dataclass
class ReportResult:
    """How one report went (:func:`build_reports`).

    Attributes
    ----------
    name, title, notebook : str
        As in its :class:`ReportSpec`.
    parameters : dict
        The parameters it ran with.
    quick : bool
        Quick mode.
    status : str
        "ok" or "failed".
    seconds : float
        Its run time (s).
    error : str
        The failure, one line.
    html, thumbnail, executed : str or None
        The page, its PNG thumbnail and the executed notebook, relative to the output folder.
    finished : str
        When it finished ("YYYY-MM-DD HH:MM").
    """

    name: str
    title: str
    notebook: str
    parameters: dict
    quick: bool
    status: str  # "ok" | "failed"
    seconds: float
    error: str = ""
    html: str | None = None  # file names relative to the output folder
    thumbnail: str | None = None
    executed: str | None = None
    finished: str = ""

    @property
    def ok(self) -> bool:
        """Whether the report ran without error."""
        return self.status == "ok"


@dataclass
class RunSummary:
    """The outcome of :func:`build_reports`.

    Attributes
    ----------
    out_dir : pathlib.Path
        The output folder.
    quick : bool
        Quick mode.
    results : list of ReportResult
        This run's reports.
    index : pathlib.Path
        ``index.html``.
    claims : pathlib.Path or None
        ``claims.html``, or None when no notebook wrote claims.
    seconds : float
        The whole run's time (s).
    cards : list of ReportResult
        What ``index.html`` shows: this run's reports and, after a partial run
        (``only``), the earlier ones still on disk.
    """

    out_dir: Path
    quick: bool
    results: list[ReportResult]
    index: Path
    claims: Path | None
    seconds: float
    cards: list[ReportResult] = field(default_factory=list)  # what index.html shows

    @property
    def failures(self) -> int:
        """The number of reports that failed."""
        return sum(not r.ok for r in self.results)

    def produced(self) -> list[Path]:
        """The files this run wrote.

        Returns
        -------
        list of pathlib.Path
            The pages and thumbnails, ``index.html`` and ``claims.html``.
        """
        paths = []
        for r in self.results:
            for rel in (r.html, r.thumbnail):
                if rel:
                    paths.append(self.out_dir / rel)
        paths.append(self.index)
        if self.claims:
            paths.append(self.claims)
        return paths


# ---------------------------------------------------------------------------------------------
# selection


def select_reports(specs: Sequence[ReportSpec], only: Iterable[str] | None) -> list[ReportSpec]:
    """The reports to run.

    Parameters
    ----------
    specs : sequence of ReportSpec
        All reports.
    only : iterable of str or None
        Names or prefixes ("fig06"); empty or None: all.

    Returns
    -------
    list of ReportSpec
        Those whose name equals or starts with one of ``only``, in the order of ``specs``.

    Raises
    ------
    ValueError
        For duplicate names in ``specs``, or an entry of ``only`` that matches none.
    """
    specs = list(specs)
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"duplicate report names: {', '.join(dup)}")
    if not only:
        return specs
    only = list(only)
    chosen = [s for s in specs if any(s.name == o or s.name.startswith(o) for o in only)]
    missing = [o for o in only if not any(s.name == o or s.name.startswith(o) for s in specs)]
    if missing:
        raise ValueError(f"no report matches {', '.join(map(repr, missing))}; "
                         f"known: {', '.join(names)}")
    return chosen


# ---------------------------------------------------------------------------------------------
# running one notebook


@contextlib.contextmanager
def _environment(values: dict):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _error_line(exc: BaseException) -> str:
    ename, evalue = getattr(exc, "ename", None), getattr(exc, "evalue", None)
    text = f"{ename}: {evalue}" if ename else f"{type(exc).__name__}: {exc}"
    text = " ".join(text.split())
    return text[:300] + ("…" if len(text) > 300 else "")


_QUIET_MANAGER = []


def quiet_shutdown_kernel_manager():
    """A jupyter kernel manager that does not interrupt the kernel when shutting it down.

    jupyter_client sends SIGINT before its shutdown request; a kernel still finishing its last
    message (say, flushing a figure) then logs ``KeyboardInterrupt caught in kernel`` on stderr
    although every cell succeeded.  The shutdown request alone stops an idle kernel (a cell
    timeout still interrupts: the manager is not shutting down then)."""
    if not _QUIET_MANAGER:
        from jupyter_client.manager import AsyncKernelManager

        class QuietShutdownKernelManager(AsyncKernelManager):
            async def _async_interrupt_kernel(self):
                if getattr(self, "shutting_down", False):
                    return
                await super()._async_interrupt_kernel()

        _QUIET_MANAGER.append(QuietShutdownKernelManager)
    return _QUIET_MANAGER[0]


def _execute(spec: ReportSpec, nb_path: Path, executed: Path, parameters: dict,
             cwd: Path, progress: bool, cell_timeout: float | None, shared=None) -> None:
    import papermill as pm

    if not nb_path.is_file():
        raise FileNotFoundError(f"notebook {nb_path} not found")
    # shared: a SharedKernel (reports.shared_kernel) whose kernel runs the notebook
    km = {} if shared is None else {"km": shared.manager()}
    with _environment(NOTEBOOK_ENV):
        pm.execute_notebook(
            str(nb_path), str(executed), parameters=parameters, kernel_name=KERNEL_NAME,
            cwd=str(cwd), progress_bar=progress, log_output=False,
            execution_timeout=cell_timeout, report_mode=False,
            extra_arguments=["--IPKernelApp.log_level=ERROR"],  # no TCP-encryption banner
            kernel_manager_class=quiet_shutdown_kernel_manager(), **km,
        )


def _load_manifest(out_dir: Path) -> list[ReportResult]:
    try:
        data = json.loads((out_dir / "index.json").read_text(encoding="utf-8"))
        return [ReportResult(**d) for d in data.get("reports", [])]
    except Exception:  # noqa: BLE001 - a missing or stale manifest is just ignored
        return []


def _write_manifest(out_dir: Path, cards: Sequence[ReportResult], quick: bool) -> None:
    from ..version import __version__

    data = {"version": __version__, "quick": quick,
            "generated": _dt.datetime.now().isoformat(timespec="seconds"),
            "reports": [asdict(r) for r in cards]}
    (out_dir / "index.json").write_text(json.dumps(data, indent=1, default=repr),
                                        encoding="utf-8")


# ---------------------------------------------------------------------------------------------
# the run


def build_reports(out_dir="reports", only=None, quick: bool = False, progress: bool | None = None,
                  *, specs: Sequence[ReportSpec] | None = None, notebooks_dir=None,
                  cell_timeout: float | None = None,
                  on_result: Callable[[ReportResult], None] | None = None,
                  on_start: Callable[[ReportSpec], None] | None = None,
                  shared_kernel: bool = False) -> RunSummary:
    """Run the reports and write their pages.

    Each report's notebook is executed with papermill, then written as one self-contained
    HTML page (code collapsed) with a PNG thumbnail; then ``claims.html`` from the claims the
    notebooks wrote, and ``index.html``.  One report's failure does not stop the others.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        The output folder ("reports").
    only : iterable of str, optional
        Run only these reports (names or prefixes, :func:`select_reports`).
    quick : bool
        Quick mode: small, fast runs.
    progress : bool, optional
        Papermill's per-cell progress bar on stderr; None: only when stdout is a terminal.
    specs : sequence of ReportSpec, optional
        The reports (default :data:`REPORTS`).
    notebooks_dir : str or pathlib.Path, optional
        Their folder (default the repository's ``notebooks/``).
    cell_timeout : float, optional
        Seconds a cell may run.
    on_start, on_result : callable, optional
        Called with each ReportSpec before it runs and each ReportResult after.
    shared_kernel : bool
        Run every notebook in one Jupyter kernel, its namespace reset between them
        (:mod:`tongue_ti.reports.shared_kernel`; the tests' quick pass): the imports and the
        Taichi kernels' build are paid once.  False (``make report``): a fresh kernel each.

    Returns
    -------
    RunSummary
    """
    t_run = time.perf_counter()
    out_dir = Path(out_dir).resolve()
    nb_dir = Path(notebooks_dir).resolve() if notebooks_dir is not None else NOTEBOOKS_DIR
    chosen = select_reports(REPORTS if specs is None else specs, only)
    if progress is None:
        progress = sys.stdout.isatty()
    executed_dir, thumbs_dir, claims_dir = (out_dir / "_executed", out_dir / "thumbs",
                                            out_dir / "claims")
    for d in (executed_dir, thumbs_dir, claims_dir):
        d.mkdir(parents=True, exist_ok=True)
    gitignore = out_dir / ".gitignore"
    if not gitignore.exists():
        gitignore.write_text("_executed/\n", encoding="utf-8")

    results: list[ReportResult] = []
    shared = None
    if shared_kernel:
        from .shared_kernel import SharedKernel

        shared = SharedKernel(quiet_shutdown_kernel_manager(), KERNEL_NAME, nb_dir)
    with shared if shared is not None else contextlib.nullcontext():
        for spec in chosen:
            if on_start:
                on_start(spec)
            params = spec.effective_parameters(quick)
            injected = {**params, "claims_dir": str(claims_dir), "report_name": spec.name}
            executed = executed_dir / f"{spec.name}.ipynb"
            html_path = out_dir / f"{spec.name}.html"
            thumb = thumbs_dir / f"{spec.name}.png"
            # stale outputs of an earlier run must not survive a failure
            for stale in (executed, thumb, *(claims_dir / f"{spec.name}.{kind}.json"
                                              for kind in ("claims", "measures", "robustness"))):
                stale.unlink(missing_ok=True)
            t0 = time.perf_counter()
            error = ""
            try:
                _execute(spec, nb_dir / spec.notebook, executed, injected, nb_dir, progress,
                         cell_timeout, shared)
            except Exception as exc:  # noqa: BLE001 - one failure must not stop the others
                error = _error_line(exc)
            seconds = time.perf_counter() - t0
            status = "failed" if error else "ok"
            res = ReportResult(name=spec.name, title=spec.title or spec.name,
                               notebook=spec.notebook, parameters=params, quick=quick,
                               status=status, seconds=seconds, error=error,
                               finished=_dt.datetime.now().strftime("%Y-%m-%d %H:%M"))
            if executed.exists():
                res.executed = executed.relative_to(out_dir).as_posix()
                try:
                    import nbformat

                    from ..templating import render

                    nb = nbformat.read(executed, as_version=4)
                    banner = render("report_banner.html.j2", title=res.title,
                                    notebook=spec.notebook, params=params, seconds=seconds,
                                    quick=quick, error=error).rstrip("\n")
                    write_html(nb, html_path, res.title, banner, bool(error), out_dir=out_dir)
                    res.html = html_path.name
                    png = first_png(nb)
                    if png:
                        write_thumbnail(png, thumb)
                        res.thumbnail = thumb.relative_to(out_dir).as_posix()
                except Exception as exc:  # noqa: BLE001
                    if not error:
                        res.status, res.error = "failed", "HTML export: " + _error_line(exc)
                    traceback.print_exc(file=sys.stderr)
            else:
                html_path.unlink(missing_ok=True)
            results.append(res)
            if shared is not None:
                shared.close_clients()  # the notebook client's channels
            if on_result:
                on_result(res)

    # cards: this run's reports plus, after a partial run, the earlier ones still on disk
    ran = {r.name for r in results}
    order = [s.name for s in (REPORTS if specs is None else specs)]
    cards = list(results)
    if only:
        for old in _load_manifest(out_dir):
            if old.name not in ran and old.name in order and old.html \
                    and (out_dir / old.html).exists():
                cards.append(old)
    cards.sort(key=lambda r: order.index(r.name) if r.name in order else len(order))

    from ..paper.claims_page import collect_claims
    from ..version import __version__

    claims_path = out_dir / "claims.html"
    try:
        claims = collect_claims(claims_dir, claims_path,
                                subtitle=f"tongue_ti {__version__}, "
                                         f"{'quick' if quick else 'full'} mode")
    except Exception:  # noqa: BLE001
        traceback.print_exc(file=sys.stderr)
        claims = None
    if claims is None:
        claims_path.unlink(missing_ok=True)
    elif not quick and out_dir == (PACKAGE_DIR.parent / "reports").resolve():
        _update_readme(claims_dir)
    _write_manifest(out_dir, cards, quick)
    index = write_index(out_dir, cards, quick, claims)
    return RunSummary(out_dir=out_dir, quick=quick, results=results, index=index, claims=claims,
                      seconds=time.perf_counter() - t_run, cards=cards)


def _update_readme(claims_dir: Path) -> None:
    """The README's claims headline from the repository's claims (the claims page's counts)."""
    from ..paper.claims_table import headline_text, summarise_dir, update_readme

    try:
        update_readme(PACKAGE_DIR.parent / "README.md", headline_text(summarise_dir(claims_dir)[1]))
    except OSError:
        traceback.print_exc(file=sys.stderr)


def run_reports(out_dir="reports", only=None, quick: bool = False, progress: bool | None = None,
                *, specs: Sequence[ReportSpec] | None = None, notebooks_dir=None,
                cell_timeout: float | None = None) -> int:
    """Execute the reports (see :func:`build_reports` for the arguments).

    Returns
    -------
    int
        The number of failed reports (0: all ok).
    """
    return build_reports(out_dir, only, quick, progress, specs=specs,
                         notebooks_dir=notebooks_dir, cell_timeout=cell_timeout).failures


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m tongue_ti.reports.report`` (what ``make report`` runs): ``--out``, ``--only``,
    ``--quick``, ``--quiet``, ``--list``.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 all ok, 1 a report failed, 2 bad arguments.
    """
    ap = argparse.ArgumentParser(prog="python -m tongue_ti.reports.report",
                                 description="Execute the report notebooks into HTML pages.")
    ap.add_argument("--out", default="reports", help="output folder (default: reports)")
    ap.add_argument("--only", action="append", metavar="NAME",
                    help="run only this report (name or prefix, e.g. fig06); repeatable")
    ap.add_argument("--quick", action="store_true", help="quick mode: small, fast runs")
    ap.add_argument("--quiet", action="store_true", help="print only the summary line")
    ap.add_argument("--list", action="store_true", help="list the registered reports and exit")
    args = ap.parse_args(argv)

    if args.list:
        for s in REPORTS:
            print(f"{s.name:<16} {s.notebook:<28} {s.parameters or ''}  {s.title}")
        return 0

    def on_start(spec):
        if not args.quiet and sys.stdout.isatty():
            print(f"{spec.name:<16} running…", end="\r", flush=True)

    def on_result(r):
        if not args.quiet:
            line = f"{r.name:<16} {r.status:<6} {r.seconds:7.1f} s"
            if r.error:
                line += f"  {r.error}"
            print(line, flush=True)

    try:
        summary = build_reports(args.out, args.only, args.quick,
                                progress=None if not args.quiet else False,
                                on_start=on_start, on_result=on_result)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    cwd = Path.cwd()

    def rel(p: Path) -> str:
        try:
            return str(p.relative_to(cwd))
        except ValueError:
            return str(p)

    produced = ", ".join(rel(p) for p in summary.produced())
    n = len(summary.results)
    print(f"{n - summary.failures}/{n} reports ok in {summary.seconds:.1f} s "
          f"({'quick' if summary.quick else 'full'}); wrote {produced}", flush=True)
    return 1 if summary.failures else 0


if __name__ == "__main__":
    sys.exit(main())
