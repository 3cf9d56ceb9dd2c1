"""Pieces every HTML report shares: the page head and style, tables of a DataFrame, a mapping as
"name = value" text, and the provenance as a folded table of dotted keys.

The style keeps a report readable at a laptop width: text in a column of at most 1150 px,
images never wider than the page, wide tables scroll inside their own box instead of widening
the page."""

from __future__ import annotations

import html
import json
import math
from typing import Any, Iterator, Mapping

import numpy as np
import pandas as pd

STYLE = (
    "body{font-family:system-ui,sans-serif;max-width:1150px;margin:2em auto;padding:0 1em;line-height:1.4}"
    "h2{margin-top:2em}.wide{overflow-x:auto;max-width:100%}table{border-collapse:collapse;margin:1em 0}"
    "td,th{border:1px solid #ccc;padding:2px 6px;font-size:85%;vertical-align:top}th{background:#f4f4f4}"
    "img{max-width:100%;height:auto}figure{display:inline-block;max-width:48%;margin:0 1em 1em 0;vertical-align:top}"
    "details summary{cursor:pointer;color:#345}pre{white-space:pre-wrap;overflow-wrap:anywhere}"
)


def esc(x: Any) -> str:
    return html.escape(str(x))


def page_head(title: str) -> str:
    """The document start up to and including ``<body>``."""
    return (f"<!doctype html><html><head><meta charset='utf-8'><meta name='viewport' content='width=device-width'>"
            f"<title>{esc(title)}</title><style>{STYLE}</style></head><body>")


def number(v: Any, fmt: str = "{:.4g}") -> str:
    """A value as a person reads it: numbers with 4 significant digits, missing values empty."""
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else fmt.format(v)
    return str(v)


def named_values(d: Mapping[str, Any] | None, fmt: str = "{:.4g}", sep: str = "; ") -> str:
    """``{"a": 0.1234567, "b": 2}`` as ``a = 0.1235; b = 2`` (a missing mapping as empty text)."""
    if not d:
        return ""
    return sep.join(f"{k} = {number(v, fmt)}" for k, v in d.items())


def table(df: pd.DataFrame, floatfmt: str = "{:.4g}") -> str:
    """A DataFrame as an HTML table (index as the first column) in a box that scrolls when wide."""
    def cell(v):
        if isinstance(v, (bool, np.bool_)):
            return "yes" if v else "no"
        if isinstance(v, float):
            return "" if not math.isfinite(v) else floatfmt.format(v)
        if isinstance(v, Mapping):
            return esc(named_values(v, floatfmt))
        if isinstance(v, (list, tuple)):
            return esc(", ".join(number(x, floatfmt) for x in v))
        return "" if v is None else esc(v)

    head = "".join(f"<th>{esc(c)}</th>" for c in [df.index.name or ""] + list(df.columns))
    body = "".join(
        "<tr>" + f"<td>{esc(i)}</td>" + "".join(f"<td>{cell(v)}</td>" for v in row) + "</tr>"
        for i, row in zip(df.index, df.itertuples(index=False))
    )
    return f"<div class='wide'><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>"


def flatten(d: Mapping, prefix: str = "") -> Iterator[tuple[str, str]]:
    """(dotted key, value as text) for every leaf of a nested mapping (lists of scalars joined;
    a list of mappings by index)."""
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            yield from flatten(v, key + ".")
        elif isinstance(v, (list, tuple)) and all(not isinstance(x, (Mapping, list, tuple)) for x in v):
            yield key, ", ".join(number(x) for x in v)
        elif isinstance(v, (list, tuple)) and all(isinstance(x, Mapping) for x in v):
            for i, x in enumerate(v):
                yield from flatten(x, f"{key}[{i}].")
        elif isinstance(v, (str, int, float)) or v is None:
            yield key, number(v)
        else:
            yield key, json.dumps(v, default=str)


def provenance_section(provenance: Mapping, heading: str = "Provenance") -> str:
    """The provenance (config hash, versions, runs, seeds, ...) as a table of dotted keys, folded
    in a ``<details>`` element so that it does not push the results down."""
    rows = list(flatten(provenance))
    df = pd.DataFrame([{"item": k, "value": v} for k, v in rows]).set_index("item") if rows else pd.DataFrame()
    inner = table(df) if rows else "<p>(none recorded)</p>"
    return (f"<h2>{esc(heading)}</h2><details><summary>{len(rows)} items: what made these results "
            f"(config, software versions, stores, seeds)</summary>{inner}</details>")
