"""The package's HTML pages come from Jinja2 templates in ``tongue_ti/templates/``.

``claims.html.j2`` (:func:`tongue_ti.claims.render_claims_html`), ``reports_index.html.j2`` and
``report_banner.html.j2`` (:mod:`tongue_ti.report`) and ``sensitivity_tables.html.j2``
(:mod:`tongue_ti.sensitivity`) render with autoescaping on: every value is
HTML-escaped unless a template marks it safe. ``notebook_page.html.j2`` extends nbconvert's
``lab`` template and is rendered by nbconvert (:func:`template_source` hands it over).
Jinja2 is imported on first use only.
"""
from __future__ import annotations

from functools import lru_cache

__all__ = ["environment", "render", "template_source"]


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


def template_source(name: str) -> str:
    """The text of the template ``name`` (for another Jinja2 environment, e.g. nbconvert's)."""
    env = environment()
    return env.loader.get_source(env, name)[0]
