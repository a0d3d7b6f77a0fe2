"""docs/results.md copies its tables from a report; this test regenerates them and compares.

The block between the markers is `symnav report --tables` of the results.json the begin
marker names (committed beside the docs), so a figure in it cannot be typed by hand or go stale
without this test failing.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from symnav.app.experiments.report_render import render_tables

DOCS = Path(__file__).resolve().parents[2] / "docs"
BEGIN = re.compile(r"<!-- begin: symnav report --tables (?P<path>\S+) -->\n")
END = "<!-- end: symnav report --tables -->"


def test_the_tables_of_results_md_are_its_reports():
    text = (DOCS / "results.md").read_text(encoding="utf-8")
    blocks = list(BEGIN.finditer(text))
    assert blocks, "docs/results.md names no report (no begin marker)"
    for block in blocks:
        end = text.index(END, block.end())
        model = json.loads((DOCS / block["path"]).read_text(encoding="utf-8"))
        assert text[block.end() : end] == render_tables(model), (
            f"docs/results.md differs from `symnav report --tables` of docs/{block['path']}"
        )
