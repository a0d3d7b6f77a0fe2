"""The reproduction report: report.md and a self-contained report.html from the report model.

The model is the plain dict `symnav reproduce` also writes as results.json (suite, title,
created, command, wall_seconds, machine, experiments, results, evaluations, failures). Both
renderings show the same content: where the suite ran several readings of the paper (each
plausible interpretation of an ambiguous passage, `default` being the suite's own settings),
first every claim's verdict under each reading, the findings in words and the readings'
legend; then per experiment its claims against the paper (with a verdict, and per reading),
its results over seeds (per reading) and its figures; then the noise check of the noisy
successes, the evaluations, the failures and the provenance of every result. A model without
readings (an older results.json) renders as it always did. A null generation count, median,
IQR or CI bound is a censored run (it never succeeded within the result's `limit`) and is
shown as `>limit`, never as a number.

report.html opens from the file system with no server and nothing fetched: the style is
inline, the figures are embedded as base64 `data:` URLs read from the report's folder, and
an experiment's video is referenced by its relative path (a file beside the page). Only the
standard library is used.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from symnav.app.experiments.report_tables import (
    CURVE_NOTE,
    Table,
    _claims_by_reading_table,
    _claims_table,
    _curve_table,
    _duration,
    _evaluations_table,
    _findings_sentences,
    _has_claims,
    _has_readings,
    _heading,
    _machine_items,
    _matrix_table,
    _noise_intro,
    _noise_line,
    _noise_runs,
    _noise_table,
    _orphan_results,
    _provenance_line,
    _reading_ids,
    _readings_table,
    _results_of,
    _results_table,
    _summary_table,
    _text,
    _timing,
    _verdict_class,
    _verdicts_table,
    censored_note,
)
from symnav.tracks.infra.atomic_file import write_text_atomic

REPORT_MD = "report.md"
REPORT_HTML = "report.html"

HEADER_BLUE = "#1f4e79"
"""Background of every claims/results table's header row: rgb(31, 78, 121)."""
FIGURE_RULE = "#dddddd"
"""The thin light-grey rule round every embedded figure."""

VERDICT_COLOURS = {
    "holds": "#c9e8c4",
    "partly": "#ffdf9e",
    "inconclusive": "#d5dfea",
    "does not hold": "#f5bdb8",
}
"""Background of a verdict cell, per verdict (green-ish, amber, light grey-blue, red-ish)."""


_IMAGE_TYPES = {
    ".png": "image/png",
    ".jpg": "image/jpeg",
    ".jpeg": "image/jpeg",
    ".gif": "image/gif",
    ".svg": "image/svg+xml",
    ".webp": "image/webp",
}

_CSS = f"""
body {{ font: 14px/1.45 system-ui, -apple-system, "Segoe UI", sans-serif; color: #222;
  margin: 0 auto; max-width: 1120px; padding: 16px 24px; background: #fff; }}
h1 {{ font-size: 24px; margin: 8px 0 12px; }}
h2 {{ font-size: 19px; margin: 28px 0 8px; border-bottom: 1px solid #ccc; }}
h3 {{ font-size: 15px; margin: 16px 0 6px; }}
code {{ font: 12px ui-monospace, "DejaVu Sans Mono", monospace; background: #f2f2f2;
  padding: 1px 3px; }}
dl.facts {{ display: grid; grid-template-columns: max-content auto; gap: 2px 12px; }}
dl.facts dt {{ font-weight: 600; }}
dl.facts dd {{ margin: 0; }}
table {{ border-collapse: collapse; margin: 6px 0 12px; }}
th, td {{ border: 1px solid #bbb; padding: 3px 7px; text-align: left; vertical-align: top; }}
table.results th {{ background: {HEADER_BLUE}; color: #fff; border-color: {HEADER_BLUE}; }}
table.summary th {{ background: #eee; }}
td.num {{ text-align: right; white-space: nowrap; }}
td.verdict {{ font-weight: 600; white-space: nowrap; }}
td.verdict-holds {{ background: {VERDICT_COLOURS["holds"]}; }}
td.verdict-partly {{ background: {VERDICT_COLOURS["partly"]}; }}
td.verdict-inconclusive {{ background: {VERDICT_COLOURS["inconclusive"]}; }}
td.verdict-does-not-hold {{ background: {VERDICT_COLOURS["does not hold"]}; }}
table.matrix th {{ font-size: 12px; }}
table.matrix th:nth-child(n+4) {{ overflow-wrap: anywhere; }}
table.matrix td.verdict {{ white-space: normal; font-size: 12px; }}
table.matrix td:nth-child(3) {{ min-width: 22em; }}
.figures {{ display: flex; flex-wrap: wrap; gap: 16px; align-items: flex-start; }}
figure {{ margin: 4px 0; }}
figcaption {{ font-size: 13px; color: #444; margin-top: 4px; max-width: 640px; }}
img.figure {{ display: block; border: 1px solid {FIGURE_RULE}; max-width: 100%;
  height: auto; }}
video {{ display: block; max-width: 640px; border: 1px solid #999; background: #000; }}
.missing {{ color: #8a1c1c; font-style: italic; }}
.note {{ color: #555; font-size: 13px; }}
"""


# -- values -----------------------------------------------------------------------------------


# -- the content, shared by both renderings ---------------------------------------------------


# -- markdown ---------------------------------------------------------------------------------

_MD_SPECIAL = re.compile(r"([\\`*|<])")


def _md(text: str) -> str:
    """Text safe inside a markdown paragraph or table cell (one line, no markup, no HTML)."""
    return _MD_SPECIAL.sub(r"\\\1", " ".join(str(text).split()))


def _md_link_text(text: str) -> str:
    """Text safe as a link's or image's text: `_md` with the brackets escaped too."""
    return re.sub(r"([\[\]])", r"\\\1", _md(text))


def _md_code(text: str) -> str:
    """`text` as a code span, however many backticks it holds."""
    text = " ".join(str(text).split())
    fence = "`"
    while fence in text:
        fence += "`"
    pad = " " if text.startswith("`") or text.endswith("`") else ""
    return f"{fence}{pad}{text}{pad}{fence}"


def _md_url(path: str) -> str:
    return quote(str(path), safe="/:._-~")


def _md_table(table: Table) -> list[str]:
    lines = [
        "| " + " | ".join(_md(header) for header in table.headers) + " |",
        "|"
        + "|".join(
            "---:" if column in table.number_columns else "---"
            for column in range(len(table.headers))
        )
        + "|",
    ]
    lines += ["| " + " | ".join(_md(cell) for cell in row) + " |" for row in table.rows]
    return [*lines, ""]


def _md_readings(model: Mapping[str, Any], level: str) -> list[str]:
    """The claims under each reading (`level` the heading's #s), the findings in words and
    the readings' legend; [] for a model of one reading or without claims."""
    if len(_reading_ids(model)) < 2 or not _has_claims(model):  # readings to set side by side
        return []
    out = [f"{level} Claims under each reading", "", *_md_table(_matrix_table(model))]
    for sentence in _findings_sentences(model):
        out += [_md(sentence), ""]
    if model.get("readings"):
        out += [f"{level}# Readings", "", *_md_table(_readings_table(model))]
    return out


def _md_verdicts(model: Mapping[str, Any]) -> list[str]:
    """Every claim and its verdict, for a model of one reading; [] without claims."""
    if not _has_claims(model):
        return []
    return ["## Claims", "", *_md_table(_verdicts_table(model))]


def _md_claims(claims: Sequence[Mapping[str, Any]], heading: str) -> list[str]:
    """The claims table, and the claims by reading when any claim has another reading."""
    out = [*_md_table(_claims_table(claims))]
    if any(_has_readings(claim) for claim in claims):
        out += [f"{heading} Claims by reading", ""] if heading else []
        out += [*_md_table(_claims_by_reading_table(claims))]
    return out


def render_tables(model: Mapping[str, Any]) -> str:
    """The report's tables alone, in markdown: where the suite ran readings, the claims under
    each reading, the findings and the readings' legend; the experiments' summary; then each
    experiment's claims (and by reading) and results (what docs/results.md copies between its
    markers, and `symnav report DIR --tables` prints)."""
    readings = _md_readings(model, "###")
    out = [*readings, *(["### Experiments", ""] if readings else [])]
    out += [*_md_table(_summary_table(model))]
    for experiment in model.get("experiments", []):
        out += [f"### {_md(_heading(experiment))}", ""]
        claims = experiment.get("claims") or []
        if claims:
            out += _md_claims(claims, "")
        results = _results_of(model, str(experiment.get("id")))
        if results:
            table = _results_table(results, _reading_ids(model))
            out += [*_md_table(table), censored_note(results), ""]
        curve = _curve_table(experiment.get("curve") or {})
        if curve:
            out += [*_md_table(curve), CURVE_NOTE, ""]
    if _noise_runs(model):  # the check's tally (report.md has every run's line)
        check = model["noise_check"]
        out += ["### Noise check", "", _md(_noise_intro(check)), "", _md(_noise_line(check)), ""]
    curves = {str(e.get("id")) for e in model.get("experiments", []) if e.get("curve")}
    evaluations = [e for e in model.get("evaluations") or [] if e.get("experiment") not in curves]
    if evaluations:  # (a curve's table holds its experiment's: report.md lists every one)
        out += ["### Evaluations", "", *_md_table(_evaluations_table(evaluations))]
    return "\n".join(out).rstrip("\n") + "\n"


def render_markdown(model: Mapping[str, Any]) -> str:
    """report.md of the report model; figure and video paths are relative to its folder."""
    out = [f"# {_md(_text(model.get('title') or 'symnav reproduction'))}", ""]
    out += _md_readings(model, "##") or _md_verdicts(model)
    out += ["## Experiments", "", *_md_table(_summary_table(model))]
    out += [
        "## This run",
        "",
        f"- Suite: {_md(_text(model.get('suite')))}",
        f"- Command: {_md_code(_text(model.get('command')))}",
        f"- Created: {_md(_text(model.get('created')))}",
        f"- Wall time: {_md(_duration(model.get('wall_seconds')))}",
    ]
    machine = _machine_items(model)
    if machine:
        out.append("- Machine: " + ", ".join(f"{_md(k)} {_md(v)}" for k, v in machine))
    out.append("")
    readings = _reading_ids(model)

    for experiment in model.get("experiments", []):
        out += [f"## {_md(_heading(experiment))}", "", _md(_timing(experiment)), ""]
        claims = experiment.get("claims") or []
        if claims:
            out += ["### Claims", "", *_md_claims(claims, "###")]
        results = _results_of(model, str(experiment.get("id")))
        if results:
            table = _results_table(results, readings)
            out += ["### Results", "", *_md_table(table), censored_note(results), ""]
        curve = _curve_table(experiment.get("curve") or {})
        if curve:
            out += ["### Held-out success", "", *_md_table(curve), CURVE_NOTE, ""]
        figures = experiment.get("figures") or []
        if figures:
            out += ["### Figures", ""]
            for figure in figures:
                caption = _text(figure.get("caption") or figure.get("path"))
                out += [f"![{_md_link_text(caption)}]({_md_url(figure.get('path', ''))})", ""]
        if experiment.get("video"):
            video = str(experiment["video"])
            out += [f"Video of the best run: [{_md_link_text(video)}]({_md_url(video)})", ""]

    orphans = _orphan_results(model)
    if orphans:
        table = _results_table(orphans, readings)
        out += ["## Other results", "", *_md_table(table), censored_note(orphans), ""]
    if _noise_runs(model):
        check = model["noise_check"]
        out += ["## Noise check", "", _md(_noise_intro(check)), ""]
        out += [*_md_table(_noise_table(check)), _md(_noise_line(check)), ""]
    evaluations = model.get("evaluations") or []
    if evaluations:
        out += ["## Evaluations", "", *_md_table(_evaluations_table(evaluations))]
    failures = model.get("failures") or []
    if failures:
        out += ["## Failures", ""]
        out += [
            f"- {_md_code(_text(f.get('run')))}: {_md(_text(f.get('message')))}" for f in failures
        ]
        out.append("")
    results = model.get("results") or []
    if results:
        out += ["## Provenance", ""]
        for result in results:
            what, runs, provenance = _provenance_line(result)
            line = f"- {_md(what)}: {_md(runs)}"
            out.append(line + (f" ({_md(provenance)})" if provenance else ""))
        out.append("")
    return "\n".join(out).rstrip("\n") + "\n"


# -- HTML -------------------------------------------------------------------------------------


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _html_table(table: Table, css_class: str = "results") -> str:
    head = "".join(f"<th>{_e(header)}</th>" for header in table.headers)
    body = []
    for row in table.rows:
        cells = []
        for column, cell in enumerate(row):
            classes = []
            if column in table.verdict_columns:
                classes += ["verdict", _verdict_class(cell)]
            if column in table.number_columns:
                classes.append("num")
            attribute = f' class="{_e(" ".join(classes))}"' if classes else ""
            cells.append(f"<td{attribute}>{_e(cell)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return (
        f'<table class="{_e(css_class)}"><thead><tr>{head}</tr></thead>'
        f"<tbody>{''.join(body)}</tbody></table>"
    )


def _html_figure(figure: Mapping[str, Any], folder: Path) -> str:
    """An embedded `<img class="figure">`, or a visible note when the file cannot be read."""
    path = str(figure.get("path", ""))
    caption = _text(figure.get("caption") or path)
    mime = _IMAGE_TYPES.get(Path(path).suffix.lower())
    if mime is None:
        return f'<p class="missing">figure not embeddable (unknown format): {_e(path)}</p>'
    try:
        data = (folder / path).read_bytes()
    except FileNotFoundError:
        return f'<p class="missing">figure missing: {_e(path)}</p>'
    except OSError as exc:
        return f'<p class="missing">figure unreadable: {_e(path)} ({_e(exc.strerror)})</p>'
    encoded = base64.b64encode(data).decode("ascii")
    return (
        f'<figure><img class="figure" src="data:{mime};base64,{encoded}" alt="{_e(caption)}">'
        f"<figcaption>{_e(caption)} <code>{_e(path)}</code></figcaption></figure>"
    )


def _html_video(video: str, folder: Path) -> str:
    """An inline player of the video beside the page (relative path), or a note."""
    if not (folder / video).is_file():
        return f'<p class="missing">video missing: {_e(video)}</p>'
    source = Path(video).as_uri() if Path(video).is_absolute() else quote(video, safe="/._-~")
    return (
        f'<figure><video controls muted preload="metadata" src="{_e(source)}"></video>'
        f"<figcaption>Best run: <code>{_e(video)}</code></figcaption></figure>"
    )


def _html_readings(model: Mapping[str, Any]) -> list[str]:
    """The claims under each reading, the findings in words and the readings' legend; [] for
    a model of one reading or without claims."""
    if len(_reading_ids(model)) < 2 or not _has_claims(model):  # readings to set side by side
        return []
    out = [
        "<h2>Claims under each reading</h2>",
        _html_table(_matrix_table(model), "results matrix"),
    ]
    out += [f"<p>{_e(sentence)}</p>" for sentence in _findings_sentences(model)]
    if model.get("readings"):
        out += ["<h3>Readings</h3>", _html_table(_readings_table(model), "summary")]
    return out


def _html_verdicts(model: Mapping[str, Any]) -> list[str]:
    """Every claim and its verdict, for a model of one reading; [] without claims."""
    if not _has_claims(model):
        return []
    return ["<h2>Claims</h2>", _html_table(_verdicts_table(model))]


def render_html(model: Mapping[str, Any], folder: Path) -> str:
    """report.html of the report model: one self-contained page (inline style, figures read
    from `folder` and embedded as base64, videos referenced relative to `folder`)."""
    folder = Path(folder)
    readings = _reading_ids(model)
    out = _html_header(model)
    for experiment in model.get("experiments", []):
        out += _html_experiment(model, experiment, readings, folder)
    out += _html_tail(model, readings)
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _html_header(model: Mapping[str, Any]) -> list[str]:
    """The page's head, title, verdicts, summary table and the facts of this run."""
    title = _text(model.get("title") or "symnav reproduction")
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title>",
        f"<style>{_CSS}</style>",
        "</head><body>",
        f"<h1>{_e(title)}</h1>",
        *(_html_readings(model) or _html_verdicts(model)),
        "<h2>Experiments</h2>",
        _html_table(_summary_table(model), "summary"),
        "<h2>This run</h2>",
        '<dl class="facts">',
        f"<dt>Suite</dt><dd>{_e(_text(model.get('suite')))}</dd>",
        f"<dt>Command</dt><dd><code>{_e(_text(model.get('command')))}</code></dd>",
        f"<dt>Created</dt><dd>{_e(_text(model.get('created')))}</dd>",
        f"<dt>Wall time</dt><dd>{_e(_duration(model.get('wall_seconds')))}</dd>",
    ]
    machine = _machine_items(model)
    if machine:
        text = ", ".join(f"{key} {value}" for key, value in machine)
        out.append(f"<dt>Machine</dt><dd>{_e(text)}</dd>")
    out.append("</dl>")
    return out


def _html_experiment(
    model: Mapping[str, Any], experiment: Mapping[str, Any], readings: list[str], folder: Path
) -> list[str]:
    """One experiment's section: its claims, results, curve, figures and video."""
    anchor = _e(re.sub(r"[^A-Za-z0-9_-]+", "-", _text(experiment.get("id"))))
    out = [
        f'<section id="{anchor}"><h2>{_e(_heading(experiment))}</h2>',
        f'<p class="note">{_e(_timing(experiment))}</p>',
    ]
    claims = experiment.get("claims") or []
    if claims:
        out += ["<h3>Claims</h3>", _html_table(_claims_table(claims))]
        if any(_has_readings(claim) for claim in claims):
            out += ["<h3>Claims by reading</h3>", _html_table(_claims_by_reading_table(claims))]
    results = _results_of(model, str(experiment.get("id")))
    if results:
        out += [
            "<h3>Results</h3>",
            _html_table(_results_table(results, readings)),
            f'<p class="note">{_e(censored_note(results).replace("`", ""))}</p>',
        ]
    curve = _curve_table(experiment.get("curve") or {})
    if curve:
        out += ["<h3>Held-out success</h3>", _html_table(curve),
                f'<p class="note">{_e(CURVE_NOTE)}</p>']  # fmt: skip
    figures = experiment.get("figures") or []
    media = [_html_figure(figure, folder) for figure in figures]
    if experiment.get("video"):
        media.append(_html_video(str(experiment["video"]), folder))
    if media:
        out += ["<h3>Figures</h3>", '<div class="figures">', *media, "</div>"]
    out.append("</section>")
    return out


def _html_tail(model: Mapping[str, Any], readings: list[str]) -> list[str]:
    """The sections after the experiments: other results, the noise check, evaluations,
    failures and provenance (each only when there is something to show)."""
    out: list[str] = []
    orphans = _orphan_results(model)
    if orphans:
        out += [
            "<h2>Other results</h2>",
            _html_table(_results_table(orphans, readings)),
            f'<p class="note">{_e(censored_note(orphans).replace("`", ""))}</p>',
        ]
    if _noise_runs(model):
        check = model["noise_check"]
        out += [
            "<h2>Noise check</h2>",
            f"<p>{_e(_noise_intro(check))}</p>",
            _html_table(_noise_table(check)),
            f"<p>{_e(_noise_line(check))}</p>",
        ]
    evaluations = model.get("evaluations") or []
    if evaluations:
        out += ["<h2>Evaluations</h2>", _html_table(_evaluations_table(evaluations))]
    failures = model.get("failures") or []
    if failures:
        out += ["<h2>Failures</h2>", "<ul>"]
        out += [
            f"<li><code>{_e(_text(f.get('run')))}</code>: {_e(_text(f.get('message')))}</li>"
            for f in failures
        ]
        out.append("</ul>")
    results = model.get("results") or []
    if results:
        out += ["<h2>Provenance</h2>", "<ul>"]
        for result in results:
            what, runs, provenance = _provenance_line(result)
            suffix = f' <span class="note">({_e(provenance)})</span>' if provenance else ""
            out.append(f"<li>{_e(what)}: <code>{_e(runs)}</code>{suffix}</li>")
        out.append("</ul>")
    return out


def write_report(model: Mapping[str, Any], folder: Path) -> tuple[Path, Path]:
    """Write report.md and report.html into the existing `folder`, each atomically; their
    paths (markdown, HTML)."""
    folder = Path(folder)
    markdown, page = folder / REPORT_MD, folder / REPORT_HTML
    write_text_atomic(markdown, render_markdown(model))
    write_text_atomic(page, render_html(model, folder))
    return markdown, page
