"""What a person opening one of the HTML reports must not see, checked on the file without a
browser (the browser check is tests/surrogate_cal/test_slow_reports_browser.py): every image it points to
exists (or is inline data), and no table cell holds raw JSON, a Python repr or a numpy repr."""

from __future__ import annotations

import re
from html.parser import HTMLParser
from pathlib import Path

# text a person should never read in a report cell: serialised containers and reprs
RAW = [
    (re.compile(r"^\s*[\[{]\s*[\"'{\[]"), "a JSON or Python container"),
    (re.compile(r"\{['\"][^'\"]+['\"]\s*:"), "a dict literal"),
    (re.compile(r"\b(np\.)?(float|int)(32|64)\("), "a numpy scalar repr"),
    (re.compile(r"\barray\(\["), "a numpy array repr"),
    (re.compile(r"<[a-zA-Z_.]+ object at 0x[0-9a-f]+>"), "an object repr"),
    (re.compile(r"\b(nan|NaN|None)\b(?!\s*(=|:))"), "a missing value shown raw"),
    (re.compile(r"\bTraceback \(most recent call last\)"), "a traceback"),
]


class _Collect(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.images: list[str] = []
        self.cells: list[str] = []
        self._cell: list[str] | None = None
        self._depth = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images.append(a.get("src") or "")
        if tag in ("td", "th"):
            self._cell = []
            self._depth += 1

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.cells.append(" ".join("".join(self._cell).split()))
            self._cell = None
            self._depth -= 1

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def report_problems(path: str | Path) -> list[str]:
    """The problems of the report at ``path``: missing images, raw values in table cells."""
    path = Path(path)
    c = _Collect()
    c.feed(path.read_text(encoding="utf-8"))
    out = []
    if not c.images:
        out.append("no image at all")
    for src in c.images:
        if not src:
            out.append("an <img> without src")
        elif not src.startswith("data:") and not (path.parent / src).is_file():
            out.append(f"image {src!r} does not exist beside the report")
    for cell in c.cells:
        for pattern, what in RAW:
            if pattern.search(cell):
                out.append(f"table cell shows {what}: {cell[:120]!r}")
                break
    return out


def assert_report_is_clean(path: str | Path) -> None:
    problems = report_problems(path)
    assert not problems, f"{path}:\n" + "\n".join(problems)
