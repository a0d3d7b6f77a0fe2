"""The reproduction report: report.md and the self-contained report.html of a report model."""

from __future__ import annotations

import base64
import re
from pathlib import Path
from typing import Any

import pytest

from symnav.app.report_render import render_html, render_markdown, write_report

QUOTE = "the symmetric network succeeds within 8 generations on all ten maps, usually under 5"
HOSTILE = "a <script>alert(1)</script> | & friends"
VIDEO = "runs/exp1/map6/symmetric/seed-0/best.mp4"


def _png(path: Path) -> bytes:
    """A tiny matplotlib plot saved as PNG at `path`; its bytes."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    figure = Figure(figsize=(1.5, 1.0), dpi=40)
    figure.add_subplot().plot([1, 2, 3], [3, 1, 2])
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, format="png")
    return path.read_bytes()


def _model() -> dict[str, Any]:
    """Two experiments, a censored result, an evaluation and a failure."""
    return {
        "suite": "quick",
        "title": "symnav reproduction: quick suite",
        "created": "2026-12-15T16:00:00+00:00",
        "command": "symnav reproduce --suite quick --out runs/quick",
        "wall_seconds": 61.2,
        "machine": {"cores": 2, "backend": "local", "jobs": 2, "symnav": "0.1.0"},
        "experiments": [
            {
                "id": "exp1",
                "title": "Symmetric against unconstrained",
                "section": "§5.1",
                "seconds": 12.3,
                "share": 0.2,
                "claims": [
                    {
                        "section": "§5.1",
                        "quote": QUOTE,
                        "paper": "≤ 8 everywhere, usually < 5",
                        "measured": "symmetric medians: map1 3, map6 >20",
                        "verdict": "partly",
                        "rule": "every symmetric median <= 8",
                    }
                ],
                "figures": [
                    {"path": "figures/exp1-generations.png", "caption": "Generations to success"}
                ],
                "video": VIDEO,
            },
            {
                "id": "exp2",
                "title": "Generalisation to unseen maps",
                "section": "§5.2",
                "seconds": 48.9,
                "share": 0.8,
                "claims": [
                    {
                        "section": "§5.2",
                        "quote": HOSTILE,
                        "paper": "most maps",
                        "measured": "1 of 1",
                        "verdict": "does not hold",
                        "rule": "success on map7",
                    }
                ],
                "figures": [{"path": "figures/exp2-missing.png", "caption": "Not drawn"}],
                "video": None,
            },
        ],
        "results": [
            {
                "experiment": "exp1",
                "setting": "map1",
                "kind": "symmetric",
                "seeds": [0, 1, 2],
                "generations_to_success": [3, 4, 2],
                "limit": 20,
                "median": 3.0,
                "iqr": [2.5, 3.5],
                "ci95": [2.0, 4.0],
                "verdict": "holds",
                "runs": [f"runs/exp1/map1/symmetric/seed-{s}" for s in range(3)],
                "provenance": {"symnav": "0.1.0", "track_sha256": "ab12cd"},
            },
            {
                "experiment": "exp1",
                "setting": "map6",
                "kind": "symmetric",
                "seeds": [0, 1],
                "generations_to_success": [None, None],
                "limit": 20,
                "median": None,
                "iqr": [None, None],
                "ci95": [None, None],
                "verdict": "does not hold",
                "runs": ["runs/exp1/map6/symmetric/seed-0", "runs/exp1/map6/symmetric/seed-1"],
                "provenance": {"symnav": "0.1.0", "track_sha256": "ef34ab"},
            },
        ],
        "evaluations": [
            {
                "experiment": "exp2",
                "run": "runs/exp2/map6/symmetric/seed-0",
                "track": "map7",
                "success": True,
                "progress_fraction": 0.81,
            }
        ],
        "failures": [{"run": "runs/exp2/map9/symmetric/seed-0", "message": "track map9 unknown"}],
    }


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """A report folder with exp1's figure and video; exp2's figure is missing."""
    _png(tmp_path / "figures" / "exp1-generations.png")
    (tmp_path / VIDEO).parent.mkdir(parents=True)
    (tmp_path / VIDEO).write_bytes(b"\x00\x00\x00\x18ftypmp42")
    return tmp_path


def test_markdown_content():
    text = render_markdown(_model())
    assert "# symnav reproduction: quick suite" in text
    assert "symnav reproduce --suite quick --out runs/quick" in text
    assert "2026-12-15T16:00:00+00:00" in text
    assert "61.2 s" in text and "12.3 s" in text and "20 %" in text and "80 %" in text
    assert "cores 2" in text
    assert QUOTE in text
    assert "| partly |" in text and "| does not hold |" in text
    assert "| map1 | symmetric | 0: 3, 1: 4, 2: 2 | 3 | [2.5, 3.5] | [2, 4] | holds |" in text
    assert "| map6 | symmetric | 0: >20, 1: >20 | >20 | [>20, >20] | [>20, >20] |" in text
    assert "None" not in text and "null" not in text
    assert "![Generations to success](figures/exp1-generations.png)" in text
    assert f"]({VIDEO})" in text
    assert "| exp2 | runs/exp2/map6/symmetric/seed-0 | map7 | yes | 81 % |" in text
    assert "track map9 unknown" in text
    assert "runs/exp1/map6/symmetric/seed-0, runs/exp1/map6/symmetric/seed-1" in text
    assert "track_sha256 ef34ab" in text


def test_markdown_neutralises_markup():
    text = render_markdown(_model())
    assert r"a \<script>alert(1)\</script> \| & friends" in text  # shown, never a tag
    row = next(line for line in text.splitlines() if "friends" in line)
    assert row.count(" | ") == 5  # six cells: the quote's `|` is escaped, it splits nothing


def test_html_escapes_and_is_self_contained(folder):
    page = render_html(_model(), folder)
    assert (
        "<script>" not in page and "&lt;script&gt;alert(1)&lt;/script&gt; | &amp; friends" in page
    )
    assert "http://" not in page and "https://" not in page
    assert "<style>" in page and "<link" not in page and ' src="http' not in page
    assert QUOTE in page
    assert "&gt;20" in page
    assert 'class="verdict verdict-partly"' in page
    assert 'class="verdict verdict-does-not-hold"' in page
    assert page.count('<table class="results">') == 4  # two claims, one results, evaluations


def test_html_embeds_the_figure(folder):
    page = render_html(_model(), folder)
    encoded = re.findall(r'<img class="figure" src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(encoded) == 1
    assert (
        base64.b64decode(encoded[0]) == (folder / "figures" / "exp1-generations.png").read_bytes()
    )
    assert "figure missing: figures/exp2-missing.png" in page


def test_html_video_relative_only_when_present(folder):
    page = render_html(_model(), folder)
    assert f'<video controls muted preload="metadata" src="{VIDEO}">' in page
    assert str(folder) not in page
    (folder / VIDEO).unlink()
    page = render_html(_model(), folder)
    assert "<video" not in page and f'src="{VIDEO}"' not in page
    assert f"video missing: {VIDEO}" in page


def test_write_report(folder):
    markdown, page = write_report(_model(), folder)
    assert (markdown, page) == (folder / "report.md", folder / "report.html")
    assert markdown.read_text(encoding="utf-8") == render_markdown(_model())
    assert page.read_text(encoding="utf-8") == render_html(_model(), folder)
    assert not [p for p in folder.iterdir() if p.name.endswith(".tmp")]
