"""``tongue-ti report``: execute the report notebooks into HTML pages (what ``make report``
runs)."""
from __future__ import annotations

from ..engine.export import MissingDependency
from .display import Progress, progress_enabled
from .outputs import check_dir_output


def cmd_report(args) -> int:
    from ..reports import report

    if args.list:
        return report.main(["--list"])
    report.select_reports(report.REPORTS, args.only)  # a bad --only fails here, before running
    check_dir_output(args.out, "--out")
    try:
        import nbformat  # noqa: F401
        import papermill  # noqa: F401
    except ImportError:
        raise MissingDependency("the reports need the notebook tools: "
                                "pip install 'tongue_ti[notebooks]'") from None
    chosen = report.select_reports(report.REPORTS, args.only)
    bar = Progress(len(chosen), "reports", progress_enabled(args), unit="report")
    count = {"done": 0}

    def on_start(spec):
        bar.update(count["done"], spec.name)

    def on_result(r):
        count["done"] += 1
        if not args.quiet:
            bar.write(f"{r.name:<16} {r.status:<6} {r.seconds:7.1f} s"
                      + (f"  {r.error}" if r.error else ""))
        bar.update(count["done"])

    summary = report.build_reports(args.out, args.only, args.quick, progress=False,
                                   on_start=on_start, on_result=on_result)
    bar.clear()
    n = len(summary.results)
    if not args.quiet:
        print(f"{n - summary.failures}/{n} reports ok in {summary.seconds:.1f} s "
              f"({'quick' if summary.quick else 'full'}); index: {summary.index}")
    return 1 if summary.failures else 0
