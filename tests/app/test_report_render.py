"""The reproduction report: report.md and the self-contained report.html of a report model."""

from __future__ import annotations

import base64
import html
import re
from copy import deepcopy
from pathlib import Path
from typing import Any

import pytest

from symnav.app.experiments.report_render import (
    VERDICT_COLOURS,
    render_html,
    render_markdown,
    render_tables,
    write_report,
)
from symnav.app.experiments.verdicts import VERDICTS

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


def _model(facts: dict[str, Any]) -> dict[str, Any]:
    """A fresh report model headed by `facts` (the `report_facts` fixture): two experiments,
    a censored result, an evaluation and a failure."""
    return {
        **deepcopy(facts),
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
                "tracks": 1,
                "success": True,
                "success_rate": 1.0,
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


def test_markdown_content(report_facts):
    text = render_markdown(_model(report_facts))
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
    assert "| exp2 | runs/exp2/map6/symmetric/seed-0 | map7 | 1 | yes | 100 % | 81 % |" in text
    assert "track map9 unknown" in text
    assert "runs/exp1/map6/symmetric/seed-0, runs/exp1/map6/symmetric/seed-1" in text
    assert "track_sha256 ef34ab" in text


def test_markdown_neutralises_markup(report_facts):
    text = render_markdown(_model(report_facts))
    assert r"a \<script>alert(1)\</script> \| & friends" in text  # shown, never a tag
    rows = [line for line in text.splitlines() if "friends" in line]
    # the first screen's claims (5 cells), the experiment's claims (6 cells): the quote's `|`
    # is escaped, it splits nothing
    assert [row.count(" | ") for row in rows] == [4, 5]


def test_html_escapes_and_is_self_contained(folder, report_facts):
    page = render_html(_model(report_facts), folder)
    assert (
        "<script>" not in page and "&lt;script&gt;alert(1)&lt;/script&gt; | &amp; friends" in page
    )
    assert "http://" not in page and "https://" not in page
    assert "<style>" in page and "<link" not in page and ' src="http' not in page
    assert QUOTE in page
    assert "&gt;20" in page
    assert 'class="verdict verdict-partly"' in page
    assert 'class="verdict verdict-does-not-hold"' in page
    # the first screen's claims, two experiments' claims, one results, evaluations
    assert page.count('<table class="results">') == 5


def test_html_embeds_the_figure(folder, report_facts):
    page = render_html(_model(report_facts), folder)
    encoded = re.findall(r'<img class="figure" src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(encoded) == 1
    assert (
        base64.b64decode(encoded[0]) == (folder / "figures" / "exp1-generations.png").read_bytes()
    )
    assert "figure missing: figures/exp2-missing.png" in page


def test_html_video_relative_only_when_present(folder, report_facts):
    page = render_html(_model(report_facts), folder)
    assert f'<video controls muted preload="metadata" src="{VIDEO}">' in page
    assert str(folder) not in page
    (folder / VIDEO).unlink()
    page = render_html(_model(report_facts), folder)
    assert "<video" not in page and f'src="{VIDEO}"' not in page
    assert f"video missing: {VIDEO}" in page


def test_write_report(folder, report_facts):
    markdown, page = write_report(_model(report_facts), folder)
    assert (markdown, page) == (folder / "report.md", folder / "report.html")
    assert markdown.read_text(encoding="utf-8") == render_markdown(_model(report_facts))
    assert page.read_text(encoding="utf-8") == render_html(_model(report_facts), folder)
    assert not [p for p in folder.iterdir() if p.name.endswith(".tmp")]


# -- readings ---------------------------------------------------------------------------------

LITERAL = "the fitness distance measured from the start in a straight line"
PAPER_WORDS = "distance is measured from the track's starting point"
HOSTILE_MD = r"a \<script>alert(1)\</script> \| & friends"


def _readings_model(facts: dict[str, Any]) -> dict[str, Any]:
    """_model(facts) with three readings: exp1 ran default and straight_distance (literal), exp2
    default and biased_baseline; a straight_distance result listed first; the findings; the
    noise check."""
    model = _model(facts)
    model["readings"] = [
        {"id": "default", "title": "the suite's own settings", "quote": "", "literal": False},
        {"id": "straight_distance", "title": LITERAL, "quote": PAPER_WORDS, "literal": True},
        {
            "id": "biased_baseline",
            "title": "the baseline's output bias | kept",
            "quote": "a bias term on each output",
            "literal": False,
        },
    ]
    exp1, exp2 = model["experiments"]
    exp1["readings"] = ["default", "straight_distance"]
    exp1["claims"][0]["readings"] = [
        {
            "reading": "default",
            "verdict": "partly",
            "measured": "symmetric medians: map1 3, map6 >20",
        },
        {"reading": "straight_distance", "verdict": "holds", "measured": "medians: map1 2, map6 7"},
    ]
    exp2["readings"] = ["default", "biased_baseline"]
    exp2["claims"][0]["readings"] = [
        {"reading": "default", "verdict": "does not hold", "measured": "1 of 1"},
        {"reading": "biased_baseline", "verdict": "inconclusive", "measured": "0 of 0 <seen>"},
    ]
    straight = {
        **model["results"][0],
        "reading": "straight_distance",
        "generations_to_success": [2, 2, 3],
        "median": 2.0,
        "iqr": [2.0, 2.5],
        "ci95": [2.0, 3.0],
        "runs": [f"runs/exp1/straight_distance/map1/symmetric/seed-{s}" for s in range(3)],
    }
    for result in model["results"]:
        result["reading"] = "default"
    model["results"].insert(0, straight)
    model["findings"] = {
        "claims": 2,
        "literal_holds": ["exp1 §5.1: within 8 generations"],
        "literal_fails": ["exp2 §5.2: most maps | all"],
        "holds_under_none": ["exp2 §5.2: most maps | all"],
        "holds_under_some": ["exp1 §5.1: within 8 generations"],
    }
    model["noise_check"] = {
        "draws": 20,
        "needed": 0.7,
        "runs": [
            {
                "run": "runs/exp1/default/map1/symmetric/seed-0",
                "experiment": "exp1",
                "reading": "default",
                "setting": "map1",
                "kind": "symmetric",
                "rate": 0.85,
                "holds": True,
            },
            {
                "run": "runs/exp1/straight_distance/map1/symmetric/seed-1",
                "experiment": "exp1",
                "reading": "straight_distance",
                "setting": "map1",
                "kind": "symmetric",
                "rate": 0.5,
                "holds": False,
            },
        ],
        "passed": 1,
        "total": 2,
    }
    return model


MATRIX_MD = [
    "| Experiment | Section | The paper's claim | default | straight_distance | biased_baseline |",
    "|---|---|---|---|---|---|",
    f"| exp1 | §5.1 | {QUOTE} | partly | holds | – |",
    f"| exp2 | §5.2 | {HOSTILE_MD} | does not hold | – | inconclusive |",
    "",
]
FINDINGS_MD = [
    "Under the paper's most literal readings, 1 of 2 claims holds: "
    "exp1 §5.1: within 8 generations.",
    "",
    r"1 claim holds under none of its literal readings: exp2 §5.2: most maps \| all.",
    "",
    r"1 claim holds under no reading: exp2 §5.2: most maps \| all.",
    "",
    "1 claim holds under some readings only: exp1 §5.1: within 8 generations.",
    "",
]
LEGEND_MD = [
    "| Reading | Title | The paper's words | Literal |",
    "|---|---|---|---|",
    "| default | the suite's own settings | – | no |",
    f"| straight_distance | {LITERAL} | {PAPER_WORDS} | yes |",
    r"| biased_baseline | the baseline's output bias \| kept | a bias term on each output | no |",
    "",
]
SUMMARY_MD = [
    "| Experiment | Section | Title | Time | Share | Claims' verdicts |",
    "|---|---|---|---:|---:|---|",
    "| exp1 | §5.1 | Symmetric against unconstrained | 12.3 s | 20 % | partly |",
    "| exp2 | §5.2 | Generalisation to unseen maps | 48.9 s | 80 % | does not hold |",
    "",
]
BY_READING_EXP1_MD = [
    "| Section | The paper's claim | Reading | Verdict | Measured |",
    "|---|---|---|---|---|",
    f"| §5.1 | {QUOTE} | default | partly | symmetric medians: map1 3, map6 >20 |",
    "|  |  | straight_distance | holds | medians: map1 2, map6 7 |",
    "",
]
BY_READING_EXP2_MD = [
    "| Section | The paper's claim | Reading | Verdict | Measured |",
    "|---|---|---|---|---|",
    f"| §5.2 | {HOSTILE_MD} | default | does not hold | 1 of 1 |",
    r"|  |  | biased_baseline | inconclusive | 0 of 0 \<seen> |",
    "",
]
RESULTS_EXP1_MD = [
    "| Reading | Setting | Kind | Generations to success (seed: generation) | Median | IQR "
    "| 95 % CI | Experiment's verdict |",
    "|---|---|---|---|---:|---:|---:|---|",
    "| default | map1 | symmetric | 0: 3, 1: 4, 2: 2 | 3 | [2.5, 3.5] | [2, 4] | holds |",
    "| default | map6 | symmetric | 0: >20, 1: >20 | >20 | [>20, >20] | [>20, >20] "
    "| does not hold |",
    "| straight_distance | map1 | symmetric | 0: 2, 1: 2, 2: 3 | 2 | [2, 2.5] | [2, 3] | holds |",
    "",
]
NOISE_MD = [
    "## Noise check",
    "",
    "Noisy successes driven again on 20 fresh noise seeds (needed: ≥ 70% reach the goal).",
    "",
    "| Run | Reading | Setting | Kind | Success rate | Holds |",
    "|---|---|---|---|---:|---|",
    "| runs/exp1/default/map1/symmetric/seed-0 | default | map1 | symmetric | 85 % | yes |",
    "| runs/exp1/straight_distance/map1/symmetric/seed-1 | straight_distance | map1 | symmetric "
    "| 50 % | no |",
    "",
    "1 of 2 holds. By reading: default 1 of 1, straight_distance 0 of 1.",
    "",
]


def _block(text: str, lines: list[str]) -> int:
    """Where `lines` stand in `text`, one after the other; asserted to be there."""
    block = "\n".join(lines)
    assert block in text, f"missing:\n{block}"
    return text.index(block)


def test_markdown_readings_matrix_findings_legend_first(report_facts):
    text = render_markdown(_readings_model(report_facts))
    matrix = text.split("## Experiments\n")[0].split("\n\n", 1)[1]  # the matrix after the title
    facts = text.split("## This run\n\n")[1].split("\n\n")[0]  # after the experiments
    assert facts.startswith("- Suite: quick\n")
    assert facts.endswith("- Machine: cores 2, backend local, jobs 2, symnav 0.1.0")
    assert text.index("## Experiments\n") < text.index("## This run\n") < text.index("## exp1")
    expected = [
        "## Claims under each reading",
        "",
        *MATRIX_MD,
        *FINDINGS_MD,
        "### Readings",
        "",
        *LEGEND_MD,
        "",
    ]
    assert matrix == "\n".join(expected)
    _block(text, ["## Experiments", "", *SUMMARY_MD])  # the default's verdicts


def test_markdown_claims_and_results_by_reading(report_facts):
    text = render_markdown(_readings_model(report_facts))
    exp1 = text.index("## exp1: ")
    exp2 = text.index("## exp2: ")
    assert exp1 < _block(text, ["### Claims by reading", "", *BY_READING_EXP1_MD]) < exp2
    assert exp2 < _block(text, ["### Claims by reading", "", *BY_READING_EXP2_MD])
    assert exp1 < _block(text, ["### Results", "", *RESULTS_EXP1_MD]) < exp2
    provenance = text[text.index("## Provenance") :]
    assert (
        "- exp1 map1 symmetric (straight_distance): runs/exp1/straight_distance/map1/symmetric/"
        "seed-0, runs/exp1/straight_distance/map1/symmetric/seed-1, "
        "runs/exp1/straight_distance/map1/symmetric/seed-2 (symnav 0.1.0; track_sha256 ab12cd)"
    ) in provenance
    assert "- exp1 map1 symmetric: runs/exp1/map1/symmetric/seed-0" in provenance


def test_markdown_noise_check_before_the_evaluations(report_facts):
    text = render_markdown(_readings_model(report_facts))
    at = _block(text, NOISE_MD)
    assert text.index("## exp2: ") < at < text.index("## Evaluations")


def test_findings_none_and_plural(report_facts):
    model = _readings_model(report_facts)
    model["findings"] = {
        "claims": 2,
        "literal_holds": [],
        "literal_fails": ["exp1 §5.1: a", "exp2 §5.2: b"],
        "holds_under_none": [],
        "holds_under_some": ["exp1 §5.1: a", "exp2 §5.2: b"],
    }
    text = render_markdown(model)
    _block(
        text,
        [
            *MATRIX_MD,
            "Under the paper's most literal readings, none of the 2 claims hold.",
            "",
            "2 claims hold under none of their literal readings: exp1 §5.1: a; exp2 §5.2: b.",
            "",
            "2 claims hold under some readings only: exp1 §5.1: a; exp2 §5.2: b.",
            "",
            "### Readings",
        ],
    )
    assert "under no reading" not in text


def test_render_tables_puts_the_readings_first(report_facts):
    text = render_tables(_readings_model(report_facts))
    expected = [
        "### Claims under each reading",
        "",
        *MATRIX_MD,
        *FINDINGS_MD,
        "#### Readings",
        "",
        *LEGEND_MD,
        "### Experiments",
        "",
        *SUMMARY_MD,
        "### exp1: Symmetric against unconstrained (§5.1)",
        "",
    ]
    assert text.startswith("\n".join(expected))
    exp1 = text.index("### exp1: ")
    exp2 = text.index("### exp2: ")
    assert exp1 < _block(text, BY_READING_EXP1_MD) < _block(text, RESULTS_EXP1_MD) < exp2
    assert exp2 < _block(text, BY_READING_EXP2_MD)
    assert (  # the check's tally, not its every run
        "\n### Noise check\n\nNoisy successes driven again on 20 fresh noise seeds (needed: ≥ "
        "70% reach the goal).\n\n1 of 2 holds. By reading: default 1 of 1, straight_distance 0 "
        "of 1.\n\n### Evaluations\n" in text
    )
    assert "| runs/exp1/default/map1/symmetric/seed-0 | default | map1 |" not in text


def test_html_readings(folder, report_facts):
    page = render_html(_readings_model(report_facts), folder)
    head = (
        "<thead><tr><th>Experiment</th><th>Section</th><th>The paper&#x27;s claim</th>"
        "<th>default</th><th>straight_distance</th><th>biased_baseline</th></tr></thead>"
    )
    row = (
        f"<tr><td>exp1</td><td>§5.1</td><td>{QUOTE}</td>"
        '<td class="verdict verdict-partly">partly</td>'
        '<td class="verdict verdict-holds">holds</td>'
        '<td class="verdict verdict-none">–</td></tr>'
        "<tr><td>exp2</td><td>§5.2</td>"
        "<td>a &lt;script&gt;alert(1)&lt;/script&gt; | &amp; friends</td>"
        '<td class="verdict verdict-does-not-hold">does not hold</td>'
        '<td class="verdict verdict-none">–</td>'
        '<td class="verdict verdict-inconclusive">inconclusive</td></tr>'
    )
    matrix = f'<h2>Claims under each reading</h2>\n<table class="results matrix">{head}<tbody>{row}'
    assert matrix in page
    first = page.index("</h1>\n<h2>Claims under each reading</h2>")  # right after the title
    assert first < page.index("<h2>Experiments</h2>") < page.index("<h2>This run</h2>")
    assert (
        "<p>Under the paper&#x27;s most literal readings, 1 of 2 claims holds: "
        "exp1 §5.1: within 8 generations.</p>\n"
        "<p>1 claim holds under none of its literal readings: exp2 §5.2: most maps | all.</p>\n"
        "<p>1 claim holds under no reading: exp2 §5.2: most maps | all.</p>\n"
        "<p>1 claim holds under some readings only: exp1 §5.1: within 8 generations.</p>\n"
        '<h3>Readings</h3>\n<table class="summary"><thead><tr><th>Reading</th><th>Title</th>'
        "<th>The paper&#x27;s words</th><th>Literal</th></tr></thead><tbody>"
        "<tr><td>default</td><td>the suite&#x27;s own settings</td><td>–</td><td>no</td></tr>"
    ) in page
    assert (
        '<h3>Claims by reading</h3>\n<table class="results"><thead><tr><th>Section</th>'
        "<th>The paper&#x27;s claim</th><th>Reading</th><th>Verdict</th><th>Measured</th>"
        f"</tr></thead><tbody><tr><td>§5.1</td><td>{QUOTE}</td><td>default</td>"
        '<td class="verdict verdict-partly">partly</td>'
        "<td>symmetric medians: map1 3, map6 &gt;20</td></tr>"
        "<tr><td></td><td></td><td>straight_distance</td>"
        '<td class="verdict verdict-holds">holds</td><td>medians: map1 2, map6 7</td></tr>'
    ) in page
    assert (
        "<tr><td>straight_distance</td><td>map1</td><td>symmetric</td><td>0: 2, 1: 2, 2: 3</td>"
        '<td class="num">2</td><td class="num">[2, 2.5]</td><td class="num">[2, 3]</td>'
        '<td class="verdict verdict-holds">holds</td></tr></tbody>'
    ) in page
    assert (
        "<h2>Noise check</h2>\n<p>Noisy successes driven again on 20 fresh noise seeds "
        "(needed: ≥ 70% reach the goal).</p>\n"
        '<table class="results"><thead><tr><th>Run</th><th>Reading</th><th>Setting</th>'
        "<th>Kind</th><th>Success rate</th><th>Holds</th></tr></thead><tbody>"
        "<tr><td>runs/exp1/default/map1/symmetric/seed-0</td><td>default</td><td>map1</td>"
        '<td>symmetric</td><td class="num">85 %</td><td>yes</td></tr>'
    ) in page
    assert (
        "</tbody></table>\n<p>1 of 2 holds. By reading: default 1 of 1, straight_distance 0 of "
        "1.</p>\n<h2>Evaluations</h2>" in page
    )
    assert page.count('<table class="results matrix">') == 1
    assert page.count('<table class="results">') == 7  # 2+2 claims, results, noise, evaluations
    assert "td.verdict-inconclusive { background: #d5dfea; }" in page


def test_an_old_model_has_no_readings_sections(folder, report_facts):
    text, page = render_markdown(_model(report_facts)), render_html(_model(report_facts), folder)
    tables = render_tables(_model(report_facts))
    for rendered in (text, page, tables):
        assert "reading" not in rendered.lower() and "Noise check" not in rendered
    assert tables.startswith("| Experiment | Section | Title | Time | Share | Claims' verdicts |")
    assert "| Setting | Kind | Generations to success (seed: generation) |" in text
    claims = "## Claims\n\n| Experiment | Section | The paper's claim | Measured | Verdict |\n"
    assert text.split("\n\n", 1)[1].startswith(claims)  # the claims, right after the title
    assert text.index("## Experiments\n") < text.index("## This run\n") < text.index("## exp1")
    assert "</h1>\n<h2>Claims</h2>\n<table" in page
    assert page.index("<h2>Experiments</h2>") < page.index("<h2>This run</h2>")


def test_a_default_only_results_table_keeps_its_columns(report_facts):
    model = _readings_model(report_facts)
    model["results"] = model["results"][1:]  # every row of the default reading
    text = render_markdown(model)
    assert "| Setting | Kind | Generations to success (seed: generation) |" in text
    assert "| Reading | Setting | Kind | Generations" not in text


def test_every_verdict_has_a_colour():
    assert set(VERDICT_COLOURS) == set(VERDICTS)


def test_runs_a_budget_stopped_read_greater_than_budget_not_the_generation_limit(
    folder, report_facts
):
    """A row of runs a car-tick budget ended shows its censored runs as `>budget` (the
    suite's generation limit is only a bound none of them reached), with the note saying
    so; a row without a budget keeps `>N`, and a report without one has no budget note."""
    from symnav.app.experiments.report_tables import BUDGET_NOTE, CENSORED_NOTE

    model = _model(report_facts)
    plain = render_markdown(model)
    assert CENSORED_NOTE in plain and BUDGET_NOTE not in plain
    censored = [r for r in model["results"] if None in r["generations_to_success"]]
    assert censored, "the model has a censored row"
    row = censored[0]
    row["car_tick_budget"] = 6_000_000
    text, page = render_markdown(model), render_html(model, folder)
    limit = row["limit"]
    cells = [line for line in text.splitlines() if f"| {row['setting']} | {row['kind']} |" in line]
    assert len(cells) == 1 and ">budget" in cells[0] and f">{limit}" not in cells[0]
    assert f"{CENSORED_NOTE} {BUDGET_NOTE}" in text
    assert html.escape(BUDGET_NOTE.replace("`", "")) in page and "&gt;budget</td>" in page
