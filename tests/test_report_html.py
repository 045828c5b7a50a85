"""The report's HTML page: the Markdown that ``write_report`` writes, rendered by Python-Markdown.

Oracle: the standard library's HTML parser reads the page back; the elements it finds
(headings, table cells, images, emphasis, code) are compared with the Markdown source.
"""
from __future__ import annotations

from html.parser import HTMLParser

from susp_ros.report import _html

MD = "\n".join([
    "# susp_ros: reproduction",
    "",
    "## Table 3: paper vs ours",
    "",
    "| quantity | paper | ours |",
    "|---|---|---|",
    "| seat a_w (m/s^2) | 0.3032 | 0.2975 |",
    "| max tyre defl < limit | yes | no |",
    "",
    "**1. The averaging time is not stated.** See `susp bag info bags/a.mcap`.",
    "",
    "![seat_acc](figures/seat_acc.png)",
    "",
])


class _Elements(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.stack: list[str] = []
        self.text: dict[str, list[str]] = {}
        self.images: list[dict[str, str | None]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "img":
            self.images.append(dict(attrs))
            return
        self.stack.append(tag)
        self.text.setdefault(tag, []).append("")

    def handle_endtag(self, tag: str) -> None:
        if self.stack and self.stack[-1] == tag:
            self.stack.pop()

    def handle_data(self, data: str) -> None:
        if self.stack:
            self.text[self.stack[-1]][-1] += data


def _parse(page: str) -> _Elements:
    p = _Elements()
    p.feed(page)
    p.close()
    return p


def test_page_has_headings_table_image_emphasis_and_code() -> None:
    page = _html(MD)
    assert page.startswith("<!doctype html>") and page.rstrip().endswith("</html>")
    e = _parse(page)
    assert e.text["title"] == ["susp_ros report"]
    assert e.text["h1"] == ["susp_ros: reproduction"]
    assert e.text["h2"] == ["Table 3: paper vs ours"]
    assert e.text["th"] == ["quantity", "paper", "ours"]
    assert e.text["td"] == ["seat a_w (m/s^2)", "0.3032", "0.2975", "max tyre defl < limit", "yes", "no"]
    assert e.text["strong"] == ["1. The averaging time is not stated."]
    assert e.text["code"] == ["susp bag info bags/a.mcap"]
    assert e.images == [{"src": "figures/seat_acc.png", "alt": "seat_acc"}]


def test_text_is_escaped() -> None:
    page = _html("| a |\n|---|\n| x < y & z |\n")
    assert "x &lt; y &amp; z" in page
    assert _parse(page).text["td"] == ["x < y & z"]


class _Tables(HTMLParser):
    """Every table of a page as its rows, each row the texts of its cells (th and td)."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[list[list[str]]] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


def table_shapes_ok(page: str) -> list[list[list[str]]]:
    """The page's tables; asserts every row has as many cells as the header row of its table."""
    p = _Tables()
    p.feed(page)
    p.close()
    for t in p.tables:
        assert t, "empty table"
        for row in t[1:]:
            assert len(row) == len(t[0]), (t[0], row)
    return p.tables


def test_table3_rows_have_as_many_cells_as_the_header() -> None:
    """Issue 20: the label 'Max road holding |Zi| FL' split its cell (unit column 'Zi', paper column 'FL')."""
    from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
    from susp_ros.core.params import PAPER_DESIGNS
    from susp_ros.report import ROWS, _table3

    graph = {n: evaluate_one(PAPER_DESIGNS[n], EpisodeConfig(mode="active" if "active" in n else "passive",
                                                            duration=2.0))
             for n in ("paper-ga-passive", "paper-ga-active")}
    tables = table_shapes_ok(_html("\n".join(_table3(graph, {}))))
    assert len(tables) == 4
    for t in tables:
        assert len(t[0]) == 7
        labels = [row[0] for row in t[1:]]
        for label, _, _, _, unit in ROWS:
            row = t[1 + labels.index(label)]  # the label whole, '|' and all
            assert row[1] == unit, row
    assert "Max road holding |Zi| FL" in [r[0] for r in tables[0]]

