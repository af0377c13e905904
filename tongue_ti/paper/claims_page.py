"""The claims page: every claims file of a report run merged into one HTML table, each of the
paper's claims counted once (:mod:`tongue_ti.paper.claims_table`)."""
from __future__ import annotations

import datetime as _dt
from pathlib import Path

from .claims import STATUS_LABELS, Claim, read_claims_dir
from .claims_table import (MEASURES, claims_headline, group_claims, headline_text,
                           load_measures, load_robustness, mark_fragile, slide_table)

__all__ = ["render_claims_html", "collect_claims"]


def render_claims_html(claims, path, title: str = "Paper claims vs. model", *,
                       subtitle: str = "", back_link: str | None = "index.html",
                       measures: dict | None = None, studies: list | None = None) -> Path:
    """Write a self-contained HTML page of the claims, each of the paper's claims counted once.

    The rows are grouped (:func:`tongue_ti.paper.claims_table.group_claims`): one row per claim
    of the paper, green (holds), red (does not hold) or grey (not measured), with its direction
    and size verdicts apart and the checks (runs, reports) inside; the model checks and the
    rows beyond the paper (:attr:`Claim.beyond_paper`) in tables of their own.  The page is the
    template ``tongue_ti/templates/claims.html.j2``.

    Parameters
    ----------
    claims : iterable of Claim or dict
        The rows.
    path : str or pathlib.Path
        The page (its folder is created).
    title, subtitle : str
        The page's headings.
    back_link : str or None
        The link back to the index ("index.html"; None for none).
    measures : dict, optional
        Node 3's measures per sequence (:func:`tongue_ti.paper.claims_table.load_measures`)
        for the slide table at the top.
    studies : list, optional
        Re-judged verdicts (:func:`tongue_ti.paper.claims_table.load_robustness`): the fragile
        marks.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    from ..templating import render

    claims = [c if isinstance(c, Claim) else Claim.from_dict(c) for c in claims]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    groups = mark_fragile(group_claims(claims), studies or [])
    counts = claims_headline(groups)
    doc = render("claims.html.j2", title=title, subtitle=subtitle, back_link=back_link,
                 labels=STATUS_LABELS, headline=headline_text(counts), counts=counts["paper"],
                 claims=[g for g in groups if g.kind == "paper"],
                 checks=[g for g in groups if g.kind == "model check"],
                 beyond=[g for g in groups if g.kind == "beyond the paper"],
                 beyond_counts=counts["beyond the paper"], n_edge=counts["paper"]["near_edge"],
                 slides=slide_table(measures) if measures else None, measures=MEASURES,
                 studies=[s.get("source", "") for s in (studies or [])],
                 now=_dt.datetime.now().strftime("%Y-%m-%d %H:%M"))
    path.write_text(doc, encoding="utf-8")
    return path


def collect_claims(json_dir, out_path=None, title: str = "Paper claims vs. model",
                   subtitle: str = "") -> Path | None:
    """Merge the claims files of a folder into one HTML page.

    Parameters
    ----------
    json_dir : str or pathlib.Path
        The folder of ``*.claims.json`` files (read sorted by name; a file that cannot be read
        becomes a row saying so).
    out_path : str or pathlib.Path, optional
        The page (default ``json_dir/../claims.html``).
    title, subtitle : str
        The page's headings.

    Returns
    -------
    pathlib.Path or None
        The page, or None when there is no claims file (then no page is written).
    """
    json_dir = Path(json_dir)
    claims = read_claims_dir(json_dir)
    if not claims:
        return None

    out_path = Path(out_path) if out_path is not None else json_dir.parent / "claims.html"
    return render_claims_html(claims, out_path, title=title, subtitle=subtitle,
                              measures=load_measures(json_dir), studies=load_robustness(json_dir))
