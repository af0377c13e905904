"""The package's HTML pages come from Jinja2 templates in ``tongue_ti/templates/``.

``claims.html.j2`` (:func:`tongue_ti.paper.claims_page.render_claims_html`), ``reports_index.html.j2`` and
``report_banner.html.j2`` (:mod:`tongue_ti.reports.report`) and ``sensitivity_tables.html.j2``
(:mod:`tongue_ti.studies.sensitivity`) and ``table.html.j2`` (:func:`html_table`, the notebooks'
tables) render with autoescaping on: every value is
HTML-escaped unless a template marks it safe. ``notebook_page.html.j2`` extends nbconvert's
``lab`` template and is rendered by nbconvert (:func:`template_source` hands it over).
Jinja2 is imported on first use only.
"""
from __future__ import annotations

from functools import lru_cache

__all__ = ["environment", "html_table", "render", "template_source"]


@lru_cache(maxsize=None)
def environment():
    """The Jinja2 environment of ``tongue_ti/templates`` (autoescaped, strict undefined)."""
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("tongue_ti", "templates"),
        autoescape=True, undefined=jinja2.StrictUndefined,
        trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
    )
    env.filters["repr"] = repr
    env.filters["fmt"] = _fmt
    return env


def _fmt(value, spec):
    """``format(value, spec)``, an em dash for a missing or non-finite number."""
    import math

    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return format(value, spec)


def render(name: str, **context) -> str:
    """The template ``name`` (e.g. ``"claims.html.j2"``) rendered with ``context``."""
    return environment().get_template(name).render(**context)


def html_table(header, rows, *, footer=None, row_classes=None, css_class=None) -> str:
    """A plain HTML table (``table.html.j2``): ``header`` the column titles, ``rows`` lists of
    cells, ``footer`` an optional last row in bold, ``row_classes`` one CSS class per row.
    Every cell is escaped (pass text, not markup); numbers are written with ``str``."""
    rows = [list(r) for r in rows]
    if row_classes is not None and len(row_classes) != len(rows):
        raise ValueError(f"row_classes: {len(row_classes)} classes for {len(rows)} rows")
    return render("table.html.j2", header=list(header), rows=rows, footer=footer,
                  row_classes=row_classes, css_class=css_class)


def template_source(name: str) -> str:
    """The text of the template ``name`` (for another Jinja2 environment, e.g. nbconvert's)."""
    env = environment()
    return env.loader.get_source(env, name)[0]
