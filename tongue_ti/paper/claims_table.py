"""The paper's claims counted once (no plotting): the claims files' rows grouped into one
:class:`PaperClaim` per claim of the paper, whatever the number of runs and reports that
checked it, with direction and size as separate verdicts, the model checks and the rows beyond
the paper apart, and a *fragile* mark where the sensitivity study changes a verdict.

:func:`claims_headline` gives the counts the claims page and the README both print
(:func:`headline_text`); :func:`update_readme` writes them into the README between its
``<!-- claims-headline -->`` markers.

The measures every page uses have one name each, defined in :data:`MEASURES`:
*slide* (``forward_slide_mm``), *path length* (``slide_path_length_mm``) and *loop area*
(``signed_loop_area_mm2``).
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from .claims import Claim, read_claims_dir

__all__ = ["MEASURES", "PAPER_SLIDES_MM", "PaperClaim", "group_claims", "claims_headline",
           "headline_text", "groups_table", "summarise_dir", "robustness_to_json", "load_robustness", "mark_fragile",
           "measures_to_json", "load_measures", "slide_table", "update_readme",
           "README_MARKERS"]

# one name per measure: (the name on every page, the code's name, unit, definition)
MEASURES = (
    ("slide", "forward_slide_mm", "mm",
     "a tracked node's forward (−x) displacement from closure onset to release, the closure "
     "being the contact of any dorsal node with the palate: + forward, − backward. Its sign is "
     "the slide's direction, its magnitude the slide's size; every claim, table and figure "
     "means this by “slide”."),
    ("path length", "slide_path_length_mm", "mm",
     "how far the node travelled from closure onset to release, whatever the direction (≥ the "
     "size of the slide)."),
    ("loop area", "signed_loop_area_mm2", "mm²",
     "the signed (shoelace) area of the node's whole path, closed back to its start: + "
     "counter-clockwise in this frame (face on the left), the paper's forward loop; − "
     "clockwise, a backward loop."),
)

# the paper's node-3 slides (mm, + forward): Figs 6–9 and §3.3.1.3's means by V1
PAPER_SLIDES_MM = {"aka": +5.0, "uku": +3.0, "iki": -2.0, "ika": -2.0}
PAPER_SLIDES_BY_V1_MM = {"a": +5.0, "u": +3.0, "i": -2.0}

README_MARKERS = ("<!-- claims-headline -->", "<!-- /claims-headline -->")
STATUSES = ("holds", "fails", "not-measured")
ASPECTS = ("direction", "size")


def _combine(rows) -> str:
    measured = [c for c in rows if c.holds is not None]
    if not measured:
        return "not-measured"
    return "holds" if all(c.holds for c in measured) else "fails"


@dataclass
class PaperClaim:
    """One claim of the paper (or one model check, or one question beyond the paper), counted
    once: every claims-file row that checks it, from any run or report, in ``rows``.

    Attributes
    ----------
    key : str
        What groups the rows: the rows' ``claim`` field, else their section and statement.
    section, paper_statement : str
        Where the paper makes it and what it says (of the first row).
    kind : str
        "paper", "model check" or "beyond the paper".
    rows : list of Claim
        The rows, in the order read; a row's ``report`` names the page that measured it.
    fragile : list of str
        Why the verdict is fragile (:func:`mark_fragile`): a study in which it changes.
    """

    key: str
    section: str
    paper_statement: str
    kind: str
    rows: list = field(default_factory=list)
    fragile: list = field(default_factory=list)

    @property
    def status(self) -> str:
        """"holds" when every measured row holds, "fails" when one does not, else
        "not-measured"."""
        return _combine(self.rows)

    def aspect(self, name) -> str | None:
        """The verdict of one aspect ("direction" or "size") over its rows; None when no row
        judges that aspect."""
        rows = [c for c in self.rows if c.aspect == name]
        return _combine(rows) if rows else None

    @property
    def aspects(self) -> dict:
        """{aspect: status} of the aspects some row judges ("direction", "size")."""
        return {a: s for a in ASPECTS if (s := self.aspect(a)) is not None}

    @property
    def near_edge(self) -> bool:
        """Whether last-bit differences could flip the verdict: a holding claim with a row near
        the edge, or a failing one whose every failing row is near the edge."""
        if self.status == "holds":
            return any(c.near_edge for c in self.rows if c.holds)
        failing = [c for c in self.rows if c.holds is False]
        return bool(failing) and all(c.near_edge for c in failing)

    @property
    def split(self) -> str:
        """"k of n checks hold" when checks of the same aspect (runs, reports) disagree, else
        "" (a direction that holds beside a size that fails is not a split: the aspects say
        it)."""
        measured = [c for c in self.rows if c.holds is not None]
        disagree = any(len({bool(c.holds) for c in measured if c.aspect == a}) > 1
                       for a in {c.aspect for c in measured})
        k = sum(bool(c.holds) for c in measured)
        return f"{k} of {len(measured)} checks hold" if disagree else ""

    @property
    def reports(self) -> list:
        """The reports that measured it, in order, each once."""
        return list(dict.fromkeys(c.report for c in self.rows if c.report))

    @property
    def ids(self) -> list:
        """The rows' ids, each once."""
        return list(dict.fromkeys(c.id for c in self.rows))


def _kind(c: Claim) -> str:
    if c.beyond_paper:
        return "beyond the paper"
    if c.section.strip().lower().startswith("model check"):
        return "model check"
    return "paper"


def _aspects_of(claims) -> dict:
    """{row id: (group key, aspect)} for rows written before claims had ``claim`` and
    ``aspect`` fields: a row ``X_direction`` is claim X's direction verdict, and the row ``X``
    beside it (same report) its size verdict."""
    out = {}
    ids = {(c.report, c.id) for c in claims}
    for c in claims:
        if c.aspect or c.claim:
            continue
        if c.id.endswith("_direction"):
            out[(c.report, c.id)] = (c.id[: -len("_direction")], "direction")
        elif (c.report, c.id + "_direction") in ids:
            out[(c.report, c.id)] = (c.id, "size")
    return out


def group_claims(claims) -> list:
    """The rows grouped into one :class:`PaperClaim` per claim, in the order of first
    appearance.

    Parameters
    ----------
    claims : iterable of Claim or dict
        The rows of every claims file (with their ``report``).

    Returns
    -------
    list of PaperClaim
        Rows with the same ``claim`` field, or (without one) the same section and statement,
        are one claim: the same claim checked in several runs or reports is counted once.
    """
    from dataclasses import replace

    claims = [c if isinstance(c, Claim) else Claim.from_dict(c) for c in claims]
    legacy = _aspects_of(claims)
    groups: dict = {}
    for c in claims:
        if (c.report, c.id) in legacy:
            key, aspect = legacy[(c.report, c.id)]
            c = replace(c, claim=key, aspect=aspect)
        key = f"claim:{c.claim}" if c.claim else f"{c.section}\n{c.paper_statement}"
        if key not in groups:
            groups[key] = PaperClaim(key=key, section=c.section, paper_statement=c.paper_statement,
                                     kind=_kind(c))
        g = groups[key]
        if c.paper_statement not in g.paper_statement:  # a pair worded in two rows
            g.paper_statement += "; " + c.paper_statement
        g.rows.append(c)
    return list(groups.values())


def claims_headline(groups) -> dict:
    """The counts of the claims page and the README.

    Parameters
    ----------
    groups : list of PaperClaim

    Returns
    -------
    dict
        {kind: {"total", "holds", "fails", "not-measured", "near_edge", "fragile",
        "direction": {status: n}, "size": {status: n}}} for "paper", "model check" and
        "beyond the paper".
    """
    out = {}
    for kind in ("paper", "model check", "beyond the paper"):
        gs = [g for g in groups if g.kind == kind]
        d = {"total": len(gs), **{s: sum(g.status == s for g in gs) for s in STATUSES},
             "near_edge": sum(g.near_edge for g in gs), "fragile": sum(bool(g.fragile) for g in gs)}
        for a in ASPECTS:
            d[a] = {s: sum(g.aspect(a) == s for g in gs) for s in STATUSES}
        out[kind] = d
    return out


def headline_text(counts: dict) -> str:
    """One sentence of :func:`claims_headline`'s counts (the claims page's and the README's)."""
    p, m = counts["paper"], counts["model check"]
    text = (f"Of the paper's {p['total']} claims, each counted once however many runs check "
            f"it, {p['holds']} hold, {p['fails']} do not and {p['not-measured']} are not "
            f"measured")
    judged = [(a, p[a]) for a in ASPECTS if sum(p[a].values())]
    if judged:
        text += " (" + "; ".join(f"{a}: {d['holds']} of {d['holds'] + d['fails']} judged hold"
                                 for a, d in judged) + ")"
    text += "."
    if p["near_edge"] or p["fragile"]:
        text += (f" {p['near_edge']} lie near the edge, {p['fragile']} change with the tongue's "
                 f"mass or damping (fragile).")
    if m["total"]:
        text += f" Model checks, not the paper's claims: {m['holds']} of {m['total']} hold."
    return text


def groups_table(groups):
    """The claims as (header, rows, row classes) for ``templating.html_table``: one row per
    claim, its direction and size verdicts, its verdict with the near-the-edge, fragile and
    split marks, and the reports that checked it."""
    label = {"holds": "holds", "fails": "does not hold", "not-measured": "not measured",
             None: "—"}
    rows = []
    for k, g in enumerate(groups):
        marks = [m for m, on in (("near the edge", g.near_edge), ("fragile", bool(g.fragile)),
                                 (g.split, bool(g.split))) if on]
        rows.append([str(k + 1), g.section, g.paper_statement, label[g.aspect("direction")],
                     label[g.aspect("size")],
                     label[g.status] + (f" ({'; '.join(marks)})" if marks else ""),
                     ", ".join(g.reports)])
    header = ["#", "section", "the paper says", "direction", "size", "verdict", "checked in"]
    return header, rows, [g.status for g in groups]


def summarise_dir(json_dir):
    """The claims of a folder counted once: (groups, counts) with the fragile marks set, as
    the claims page and the README count them."""

    groups = mark_fragile(group_claims(read_claims_dir(json_dir)), load_robustness(json_dir))
    return groups, claims_headline(groups)


# ---------------------------------------------------------------------------------------------
# studies that re-judge the claims: the fragile marks


def robustness_to_json(source: str, label: str, columns, rows, path) -> Path:
    """Write a study's verdicts over its points, ``<claims_dir>/<source>.robustness.json``.

    Parameters
    ----------
    source : str
        The report ("sensitivity").
    label : str
        What varies ("mass and damping").
    columns : list of str
        The points' labels.
    rows : list of dict
        ``{"id", "section", "paper_statement", "verdicts": [status per point]}``.
    path : str or pathlib.Path
        The file.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"source": source, "label": label, "columns": list(columns), "rows": list(rows)}
    path.write_text(json.dumps(data, indent=1, ensure_ascii=False), encoding="utf-8")
    return path


def load_robustness(json_dir) -> list:
    """The ``*.robustness.json`` files of a folder (unreadable ones skipped)."""
    out = []
    for f in sorted(Path(json_dir).glob("*.robustness.json")):
        try:
            out.append(json.loads(f.read_text(encoding="utf-8")))
        except (ValueError, OSError):
            continue
    return out


def mark_fragile(groups, studies) -> list:
    """Set each claim's ``fragile`` notes from the studies (:func:`load_robustness`): a claim is
    fragile when a study's verdicts for one of its rows (same id, or same section and
    statement) are not all the same.  Returns ``groups``."""
    for g in groups:
        ids = set(g.ids)
        for st in studies:
            for r in st.get("rows", []):
                same = r.get("id") in ids or (r.get("section") == g.section and
                                              r.get("paper_statement") == g.paper_statement)
                verdicts = [v for v in r.get("verdicts", []) if v in ("holds", "fails")]
                if not same or len(set(verdicts)) < 2:
                    continue
                k = verdicts.count("holds")
                note = (f"{r.get('id')}: holds in {k} of {len(verdicts)} "
                        f"{st.get('label', st.get('source', ''))} points ({st.get('source')})")
                if note not in g.fragile:
                    g.fragile.append(note)
    return groups


# ---------------------------------------------------------------------------------------------
# measures: node 3's slides for the table at the top of the claims page


def measures_to_json(measures: dict, path) -> Path:
    """Write ``{sequence: {"forward_slide_mm", "slide_path_length_mm", "signed_loop_area_mm2",
    "loop_orientation"}}`` (node 3) as ``<claims_dir>/<report>.measures.json``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"node3": measures}, indent=1, ensure_ascii=False),
                    encoding="utf-8")
    return path


def load_measures(json_dir) -> dict:
    """Every ``*.measures.json`` of a folder merged: {sequence: {measure: value}} (node 3)."""
    out: dict = {}
    for f in sorted(Path(json_dir).glob("*.measures.json")):
        try:
            data = json.loads(f.read_text(encoding="utf-8"))
        except (ValueError, OSError):
            continue
        for s, m in (data.get("node3") or {}).items():
            out.setdefault(s, {}).update(m)
    return out


def slide_table(measures: dict) -> dict:
    """The claims page's compact table: the paper's and the model's node-3 slides.

    Parameters
    ----------
    measures : dict
        :func:`load_measures`.

    Returns
    -------
    dict
        ``{"columns": [...], "paper": [...], "model": [...], "path": [...], "area": [...]}``;
        per-sequence columns then the means by V1 (None where not measured).
    """
    import math

    def num(s, k):
        v = (measures.get(s) or {}).get(k)
        return None if v is None or not math.isfinite(v) else float(v)

    seqs = list(PAPER_SLIDES_MM)
    cols = [f"[{s}]" for s in seqs] + [f"mean by V1: [{v}]" for v in PAPER_SLIDES_BY_V1_MM]
    model = [num(s, "forward_slide_mm") for s in seqs]
    path = [num(s, "slide_path_length_mm") for s in seqs]
    area = [num(s, "signed_loop_area_mm2") for s in seqs]
    for v1 in PAPER_SLIDES_BY_V1_MM:  # the mean over the three V2, when all three closed
        vals = [num(s, "forward_slide_mm") for s in measures if s[0] == v1]
        ok = len(vals) == 3 and all(v is not None for v in vals)
        model.append(sum(vals) / 3 if ok else None)
        path.append(None)
        area.append(None)
    paper = list(PAPER_SLIDES_MM.values()) + list(PAPER_SLIDES_BY_V1_MM.values())
    return {"columns": cols, "paper": paper, "model": model, "path": path, "area": area}


def update_readme(readme, text: str) -> bool:
    """Put ``text`` between the README's :data:`README_MARKERS`; False (nothing written) when
    the README has no markers or already says it."""
    readme = Path(readme)
    if not readme.is_file():
        return False
    doc = readme.read_text(encoding="utf-8")
    a, b = README_MARKERS
    pat = re.compile(re.escape(a) + r".*?" + re.escape(b), re.S)
    if not pat.search(doc):
        return False
    new = pat.sub(lambda _: f"{a}\n{text}\n{b}", doc, count=1)
    if new == doc:
        return False
    readme.write_text(new, encoding="utf-8")
    return True
