"""The paper's claims next to the model's measured values (docs/model.md, Measured outcomes).

Notebooks measure claims and write them with :func:`claims_to_json` to
``<claims_dir>/<report name>.claims.json``; :func:`collect_claims` merges those files into one
HTML table. A claim is shown as holding only when ``holds is True``; ``None`` means the run did
not measure it.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path

__all__ = ["Claim", "claims_to_json", "claims_from_json",
           "read_claims_dir", "format_claim", "verdicts_html"]


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and what this run measured.

    Attributes
    ----------
    id : str
        A short unique name ("fig8_iki_backward").
    section : str
        Where the paper makes it ("§3.2.1, Fig 8"); a section starting with "beyond the
        paper" marks a row the paper does not make (:attr:`beyond_paper`).
    paper_statement : str
        What the paper says.
    measured : str
        What the model gave, with units.
    tolerance : str
        How the verdict was judged.
    holds : bool or None
        True (measured, holds), False (measured, does not hold), None (not measured).
    report : str
        The report that measured it (filled in by :func:`collect_claims` when empty).
    margin : str
        How far the deciding measured value lies from its threshold (text with unit; positive
        on the side of the verdict's "holds").
    near_edge : bool
        True when that distance is so small that the verdict could flip with last-bit
        differences between machines or a tighter solver (:data:`tongue_ti.paper.judges.EDGE_BAND`).
    aspect : str
        "direction" or "size" when the row judges one aspect of a claim that has both (the
        slide's direction and its size are separate verdicts), else "".
    claim : str
        The claim the row belongs to when several rows judge one claim's aspects ("slide_v1_a");
        "" groups the row by its section and statement
        (:func:`tongue_ti.paper.claims_table.group_claims`).
    """

    id: str
    section: str
    paper_statement: str
    measured: str = ""
    tolerance: str = ""
    holds: bool | None = None
    report: str = ""
    margin: str = ""
    near_edge: bool = False
    aspect: str = ""
    claim: str = ""

    @property
    def beyond_paper(self) -> bool:
        """A row the paper does not make (its ``section`` starts with "beyond the paper", e.g.
        the SPEECHart speakers): listed apart from the paper's claims."""
        return self.section.lower().startswith("beyond the paper")

    @property
    def status(self) -> str:
        """"holds", "fails" or "not-measured" (only a literal True counts as holding)."""
        if self.holds is True:
            return "holds"
        if self.holds is False:
            return "fails"
        return "not-measured"

    @classmethod
    def from_dict(cls, d: dict) -> "Claim":
        """A Claim from a dict (one entry of a claims file).

        Parameters
        ----------
        d : dict
            The fields; unknown keys are dropped, non-string texts converted, and a ``holds`` that
            is not a JSON true/false is "not measured".

        Returns
        -------
        Claim
        """
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in names}
        holds = kw.get("holds")
        # anything but a JSON true/false (a string, a number) is "not measured"
        kw["holds"] = holds if isinstance(holds, bool) else None
        for k in ("id", "section", "paper_statement", "measured", "tolerance", "report", "margin",
                  "aspect", "claim"):
            if k in kw and kw[k] is not None and not isinstance(kw[k], str):
                kw[k] = str(kw[k])
        kw["near_edge"] = kw.get("near_edge") is True
        return cls(**kw)


def format_claim(c: "Claim") -> str:
    """One line for a notebook or a terminal.

    Parameters
    ----------
    c : Claim
        The claim.

    Returns
    -------
    str
        Its status, id, measured value and margin (marked when near the edge).
    """
    line = f"{c.status:>12}  {c.id}: {c.measured}"
    if c.margin:
        line += f"  [margin {c.margin}" + ("; NEAR THE EDGE" if c.near_edge else "") + "]"
    return line


def verdicts_html(claims, *, title: str = "") -> str:
    """The verdicts of a report's claims as an HTML table (for a notebook, under its figure):
    per row the paper's statement, what the model gave, the tolerance, the margin and the
    verdict, coloured (``templating.html_table``'s "claims" style)."""
    from ..templating import html_table

    claims = [c if isinstance(c, Claim) else Claim.from_dict(c) for c in claims]
    rows = [[c.section, c.paper_statement + (f" ({c.aspect})" if c.aspect else ""),
             c.measured or "—", c.tolerance or "—", c.margin or "—",
             STATUS_LABELS[c.status] + (" (near the edge)" if c.near_edge else "")] for c in claims]
    table = html_table(["section", "the paper says", "the model gives", "tolerance", "margin",
                        "verdict"], rows, row_classes=[c.status for c in claims],
                       css_class="claims")
    from html import escape

    return (f"<p><b>{escape(title)}</b></p>" if title else "") + table


STATUS_LABELS = {"holds": "holds", "fails": "does not hold", "not-measured": "not measured"}


def claims_to_json(claims, path) -> Path:
    """Write claims as JSON, ``{"claims": [...]}``.

    Parameters
    ----------
    claims : iterable of Claim or dict
        The claims.
    path : str or pathlib.Path
        The file (its folder is created); a notebook writes
        ``<claims_dir>/<report name>.claims.json``.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    items = [asdict(c if isinstance(c, Claim) else Claim.from_dict(c)) for c in claims]
    path.write_text(json.dumps({"claims": items}, indent=1, ensure_ascii=False), encoding="utf-8")
    return path


def claims_from_json(path) -> list[Claim]:
    """Read a file written by :func:`claims_to_json` (a bare JSON list is accepted too).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    list of Claim
    """
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    if isinstance(data, dict):
        data = data.get("claims", [])
    return [Claim.from_dict(d) for d in data]


def read_claims_dir(json_dir) -> list:
    """Every row of a folder's ``*.claims.json`` files, each with its ``report`` (the file's
    stem); a file that cannot be read becomes a row saying so."""
    json_dir = Path(json_dir)
    files = sorted(json_dir.glob("*.claims.json")) if json_dir.is_dir() else []
    claims: list[Claim] = []
    for f in files:
        source = f.name[: -len(".claims.json")]
        try:
            found = claims_from_json(f)
        except (ValueError, TypeError, OSError) as exc:  # a broken file is shown, not fatal
            found = [Claim(id=f"{source}: unreadable", section="", report=source,
                           paper_statement=f"{f.name} could not be read: {exc}")]
        for c in found:
            claims.append(c if c.report else Claim(**{**asdict(c), "report": source}))
    return claims
