"""The pages of the reports (:mod:`tongue_ti.reports.report` runs the notebooks): one executed
notebook as a self-contained HTML page, its thumbnail (the page's main figure) and the index.

A page shows no local path: the papermill parameters' ``claims_dir`` is shown relative to the
page, and any other absolute path of the output folder, the repository or the user's home in a
cell's source or text output is written relative to them (:func:`scrub_paths`).
"""
from __future__ import annotations

import base64
import datetime as _dt
import re
from pathlib import Path
from typing import Sequence

from ..runtime import PACKAGE_DIR

__all__ = ["MAIN_FIGURE_TAG", "write_html", "first_png", "write_thumbnail", "write_index",
           "scrub_paths"]

# a cell tagged so gives the page's thumbnail (else the first figure of the page)
MAIN_FIGURE_TAG = "main-figure"


# ---------------------------------------------------------------------------------------------
# HTML of one executed notebook

def _html_exporter():
    from jinja2 import DictLoader
    from nbconvert import HTMLExporter

    from ..templating import template_source

    # extends nbconvert's lab template; only this one template is handed to nbconvert
    page = template_source("notebook_page.html.j2")
    return HTMLExporter(
        template_name="lab", extra_loaders=[DictLoader({"tt_report.html.j2": page})],
        template_file="tt_report.html.j2", exclude_input_prompt=True,
        exclude_output_prompt=True, embed_images=True,
    )


def _has_math(nb) -> bool:
    return any(c.cell_type == "markdown" and ("$" in c.source or "\\(" in c.source)
               for c in nb.cells)


def write_html(nb, path: Path, title: str, banner: str, failed: bool, *, out_dir=None) -> None:
    """Write the executed notebook ``nb`` as the page ``path`` (paths scrubbed,
    :func:`scrub_paths`, relative to ``out_dir``, default the page's folder)."""
    nb.metadata["title"] = title
    scrub_paths(nb, Path(out_dir) if out_dir is not None else Path(path).parent)
    resources = {"tt_math": _has_math(nb), "tt_banner": banner,
                 "tt_banner_class": "failed" if failed else ""}
    body, _ = _html_exporter().from_notebook_node(nb, resources=resources)
    path.write_text(body, encoding="utf-8")


def _path_subs(out_dir: Path) -> list:
    """(absolute prefix, what a page shows instead), longest first."""
    repo = PACKAGE_DIR.parent
    subs = {str(Path(out_dir).resolve()): ".", str(Path(out_dir)): ".", str(repo): "<repository>",
            str(repo.parent): "<repository>/..", str(Path.home()): "~"}
    return sorted(((k, v) for k, v in subs.items() if len(k) > 1), key=lambda kv: -len(kv[0]))


def scrub_paths(nb, out_dir: Path):
    """Rewrite the local absolute paths in ``nb``'s code sources and text outputs: the output
    folder becomes ".", the repository "<repository>", the home folder "~"; the injected
    ``claims_dir`` parameter reads ``"claims"`` (the folder beside the page).  Returns ``nb``."""
    # a path starts after a character no base64 run has, so embedded images stay intact
    subs = [(re.compile(r"(?<![A-Za-z0-9+/])" + re.escape(k)), v) for k, v in _path_subs(out_dir)]

    def fix(text):
        for pat, v in subs:
            text = pat.sub(lambda _m, v=v: v, text)
        return text

    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        src = cell.source
        if "injected-parameters" in cell.get("metadata", {}).get("tags", []):
            src = re.sub(r'^claims_dir = .*$', 'claims_dir = "claims"  # beside this page',
                         src, flags=re.M)
        cell.source = fix(src)
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream":
                t = out.get("text", "")
                out["text"] = fix("".join(t) if isinstance(t, list) else t)
            for key in ("text/plain", "text/html", "text/markdown"):
                data = out.get("data", {})
                if key in data:
                    v = data[key]
                    data[key] = fix("".join(v) if isinstance(v, list) else v)
            if out.get("output_type") == "error":
                out["traceback"] = [fix(line) for line in out.get("traceback", [])]
    return nb


def first_png(nb) -> bytes | None:
    """The PNG of the page's main figure: the first image of a cell tagged
    :data:`MAIN_FIGURE_TAG`, else the first image of the notebook; None without one."""
    cells = [c for c in nb.cells if c.cell_type == "code"]
    tagged = [c for c in cells if MAIN_FIGURE_TAG in c.get("metadata", {}).get("tags", [])]
    for cell in tagged + cells:
        for out in cell.get("outputs", []):
            data = out.get("data", {}) if isinstance(out, dict) else {}
            png = data.get("image/png")
            if png:
                if isinstance(png, list):
                    png = "".join(png)
                return base64.b64decode(png)
    return None


def write_thumbnail(png: bytes, path: Path, width: int = 360) -> None:
    """Scale the PNG down to ``width`` pixels (matplotlib), or copy it when that fails."""
    try:
        import io

        import matplotlib.image as mpimg
        from matplotlib.figure import Figure

        img = mpimg.imread(io.BytesIO(png), format="png")
        h, w = img.shape[:2]
        if w > width:
            dpi = 100
            fig = Figure(figsize=(width / dpi, width * h / w / dpi), dpi=dpi)
            ax = fig.add_axes((0, 0, 1, 1))
            ax.imshow(img, interpolation="antialiased")
            ax.set_axis_off()
            fig.savefig(path, dpi=dpi)
            return
    except Exception:  # noqa: BLE001 - a thumbnail is never worth a failure
        pass
    path.write_bytes(png)


# ---------------------------------------------------------------------------------------------
# index page

def write_index(out_dir: Path, cards: Sequence, quick: bool,
                claims: Path | None) -> Path:
    """Write ``out_dir/index.html`` (the template ``templates/reports_index.html.j2``).

    Parameters
    ----------
    out_dir : pathlib.Path
        The output folder.
    cards : sequence of tongue_ti.reports.report.ReportResult
        The reports shown.
    quick : bool
        Quick mode.
    claims : pathlib.Path or None
        ``claims.html``, linked when it exists.

    Returns
    -------
    pathlib.Path
        The page.
    """
    from ..version import __version__
    from ..templating import render

    out_dir = Path(out_dir)
    doc = render("reports_index.html.j2", cards=list(cards), quick=quick, version=__version__,
                 now=_dt.datetime.now().strftime("%Y-%m-%d %H:%M"),
                 n_failed=sum(r.status != "ok" for r in cards),
                 claims_link=claims.name if claims is not None and claims.exists() else None)
    path = out_dir / "index.html"
    path.write_text(doc, encoding="utf-8")
    return path


