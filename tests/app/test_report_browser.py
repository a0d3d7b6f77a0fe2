"""report.html in a real browser: headless Chromium opens it from the file system and takes a
screenshot, in which the tables and the embedded figures must be seen rendered.

The page gives every claims/results table a header row of exactly rgb(31, 78, 121), which the
screenshot is searched for. Each embedded figure is found by its own pixels: the PNG the page
embeds must appear in the screenshot at its own size, pixel for pixel (give or take
TOLERANCE), exactly once; the product carries no colour for the test. Without Chromium the
test skips with one line saying what to install, unless SYMNAV_REQUIRE_BROWSER=1 (as
`.ci/run` sets, after installing Debian's `chromium` package), when it fails.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from symnav.app.experiments.report_render import VERDICT_COLOURS, write_report

pytestmark = pytest.mark.slow  # (pyproject.toml: what slow holds)

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
WIDTH, HEIGHT = 1200, 2800
HEADER = (31, 78, 121)
LINE = (31, 119, 180)  # matplotlib's C0, the first plotted line
TOLERANCE = 2  # per channel, for anti-aliasing
FIGURES = {"figures/exp1-generations.png": (4.0, 3.0), "figures/exp2-progress.png": (5.0, 2.5)}
DPI = 80  # 320 x 240 and 400 x 200 px


REQUIRE = "SYMNAV_REQUIRE_BROWSER"
"""Set to 1 (as .ci/run does), a missing browser fails this test instead of skipping it."""


def _browser() -> str:
    for name in BROWSERS:
        found = shutil.which(name)
        if found:
            return found
    message = (
        "Chromium is missing (none of chromium, chromium-browser, google-chrome is on PATH); "
        "install it to run this test (Debian: apt-get install chromium)"
    )
    if os.environ.get(REQUIRE) == "1":
        pytest.fail(f"{message}, which {REQUIRE}=1 requires")
    pytest.skip(message)


def _plot(path: Path, size: tuple[float, float]) -> tuple[int, int]:
    """A matplotlib plot (two lines, C0 and C1) as a PNG at `path`; its (width, height) px."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, dpi=DPI)
    axes = figure.add_subplot()
    axes.plot([1, 2, 3, 4], [3, 1, 2, 4], color="C0", linewidth=2)
    axes.plot([1, 2, 3, 4], [1, 2, 3, 2], color="C1", linewidth=2)
    axes.set_xlabel("generation")
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, format="png")
    return round(size[0] * DPI), round(size[1] * DPI)


def _claim(section: str, verdict: str) -> dict[str, str]:
    return {
        "section": section,
        "quote": "the symmetric network succeeds within 8 generations on all ten maps",
        "paper": "≤ 8 everywhere",
        "measured": "medians 3 and >20",
        "verdict": verdict,
        "rule": "every symmetric median <= 8",
    }


def _result(setting: str, counts: list[int | None], median: float | None) -> dict[str, Any]:
    return {
        "experiment": "exp1",
        "setting": setting,
        "kind": "symmetric",
        "seeds": list(range(len(counts))),
        "generations_to_success": counts,
        "limit": 20,
        "median": median,
        "iqr": [median, median],
        "ci95": [median, None],
        "verdict": "holds" if median is not None else "does not hold",
        "runs": [f"runs/exp1/{setting}/symmetric/seed-{s}" for s in range(len(counts))],
        "provenance": {"symnav": "0.1.0", "track_sha256": "ab12cd"},
    }


def _model(facts: dict[str, Any]) -> dict[str, Any]:
    """A report model headed by `facts` (the `report_facts` fixture), with FIGURES."""
    paths = list(FIGURES)
    return {
        **facts,
        "experiments": [
            {
                "id": "exp1",
                "title": "Symmetric against unconstrained",
                "section": "§5.1",
                "seconds": 12.3,
                "share": 0.2,
                "claims": [_claim("§5.1", "holds"), _claim("§5.1", "partly")],
                "figures": [{"path": paths[0], "caption": "Generations to success per map"}],
                "video": None,
            },
            {
                "id": "exp2",
                "title": "Generalisation",
                "section": "§5.2",
                "seconds": 48.9,
                "share": 0.8,
                "claims": [_claim("§5.2", "does not hold"), _claim("§5.2", "inconclusive")],
                "figures": [{"path": paths[1], "caption": "Progress on unseen maps"}],
                "video": None,
            },
        ],
        "results": [_result("map1", [3, 2, 4], 3.0), _result("map6", [None, None, None], None)],
        "evaluations": [
            {
                "experiment": "exp2",
                "run": "runs/exp1/map1/symmetric/seed-0",
                "track": "map7",
                "success": True,
                "progress_fraction": 0.81,
            }
        ],
        "failures": [{"run": "runs/exp2/map9/symmetric/seed-0", "message": "track map9 unknown"}],
    }


def _screenshot(browser: str, page: Path, tmp_path: Path) -> np.ndarray:
    """Headless Chromium's WIDTH x HEIGHT screenshot of `page`, as an RGB uint8 array."""
    from PIL import Image  # Pillow: a dependency of matplotlib

    out = tmp_path / "screenshot.png"
    home = tmp_path / "home"
    home.mkdir()
    command = [
        browser,
        "--headless=new",
        "--no-sandbox",  # needed when running as root
        "--disable-gpu",
        "--hide-scrollbars",
        "--force-device-scale-factor=1",
        "--no-first-run",
        "--no-default-browser-check",
        f"--user-data-dir={tmp_path / 'chromium-profile'}",
        f"--window-size={WIDTH},{HEIGHT}",
        f"--screenshot={out}",
        page.resolve().as_uri(),
    ]
    env = {**os.environ, "HOME": str(home), "XDG_CONFIG_HOME": str(home / ".config")}
    env["XDG_CACHE_HOME"] = str(home / ".cache")
    process = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # its own process group: a hung browser is killed whole
    )
    try:
        _, stderr = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        pytest.fail(f"{browser} took more than 60 s to take a screenshot of {page}")
    assert process.returncode == 0 and out.is_file(), (
        f"{browser} failed ({process.returncode}):\n" + "\n".join(stderr.splitlines()[-20:])
    )
    with Image.open(out) as image:
        return np.asarray(image.convert("RGB"))


def _mask(pixels: np.ndarray, colour: tuple[int, int, int]) -> np.ndarray:
    """Where `pixels` is `colour`, give or take TOLERANCE per channel."""
    near = np.ones(pixels.shape[:2], dtype=bool)
    for channel, value in enumerate(colour):
        plane = pixels[..., channel]
        near &= (plane >= value - TOLERANCE) & (plane <= value + TOLERANCE)
    return near


def _distinct(pixels: np.ndarray) -> int:
    """How many different colours `pixels` holds."""
    packed = pixels.astype(np.uint32)
    return len(np.unique((packed[..., 0] << 16) | (packed[..., 1] << 8) | packed[..., 2]))


def _bands(rows: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) of each run of consecutive True rows."""
    bands: list[tuple[int, int]] = []
    for row in np.flatnonzero(rows):
        if bands and row == bands[-1][1] + 1:
            bands[-1] = (bands[-1][0], int(row))
        else:
            bands.append((int(row), int(row)))
    return bands


def _components(mask: np.ndarray) -> list[tuple[int, int, int, int, int]]:
    """(top, left, bottom, right, pixels) of each 8-connected region of `mask`."""
    left = set(zip(*(axis.tolist() for axis in np.nonzero(mask))))
    found = []
    while left:
        start = left.pop()
        queue, members = deque([start]), [start]
        while queue:
            y, x = queue.popleft()
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    neighbour = (y + dy, x + dx)
                    if neighbour in left:
                        left.remove(neighbour)
                        queue.append(neighbour)
                        members.append(neighbour)
        ys, xs = zip(*members)
        found.append((min(ys), min(xs), max(ys), max(xs), len(members)))
    return sorted(found)


def _png_pixels(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


def _find(pixels: np.ndarray, picture: np.ndarray) -> list[tuple[int, int]]:
    """(top, left) of every place where `picture` stands in `pixels`, each channel within
    TOLERANCE: anchored on the picture's first pixel of the plotted line (C0)."""
    anchor = np.argwhere(_mask(picture, LINE))
    assert anchor.size, "the picture has no plotted line to anchor on"
    ay, ax = (int(v) for v in anchor[0])
    height, width = picture.shape[:2]
    found = []
    for y, x in np.argwhere(_mask(pixels, LINE)):
        top, left = int(y) - ay, int(x) - ax
        if top < 0 or left < 0 or top + height > pixels.shape[0] or left + width > pixels.shape[1]:
            continue
        window = pixels[top : top + height, left : left + width].astype(np.int16)
        if np.abs(window - picture.astype(np.int16)).max() <= TOLERANCE:
            found.append((top, left))
    return found


def test_report_renders_in_chromium(tmp_path, report_facts):
    browser = _browser()
    sizes = [_plot(tmp_path / path, size) for path, size in FIGURES.items()]
    _, page = write_report(_model(report_facts), tmp_path)
    tables = page.read_text(encoding="utf-8").count('<table class="results">')
    assert tables == 5  # the first screen's claims, three claims or results, the evaluations

    pixels = _screenshot(browser, page, tmp_path)
    assert pixels.shape == (HEIGHT, WIDTH, 3)
    colours = _distinct(pixels)
    assert colours > 200, f"the screenshot looks blank: {colours} distinct colours"
    assert (pixels[-200:] == 255).all(), "the page does not fit the screenshot; enlarge it"

    # Table headers: a horizontal band of header blue per table, hundreds of px wide.
    header = _mask(pixels, HEADER)
    assert header.sum() > 5_000, f"only {header.sum()} header-blue pixels: no table rendered"
    bands = [b for b in _bands(header.sum(axis=1) >= 150) if b[1] - b[0] >= 10]
    assert len(bands) == tables, f"header bands at rows {bands}, expected {tables} tables"

    # Figures: each PNG's own pixels, found once in the screenshot at the PNG's own size.
    for path, size in zip(FIGURES, sizes):
        places = _find(pixels, _png_pixels(tmp_path / path))
        assert len(places) == 1, f"{path} ({size[0]} x {size[1]} px) seen at {places}"
        top, left = places[0]
        inside = pixels[top : top + size[1], left : left + size[0]]
        assert _mask(inside, LINE).sum() > 100 and _distinct(inside) > 30

    # Verdict cells: each verdict's own background.
    for verdict, colour in VERDICT_COLOURS.items():
        rgb = tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))
        assert _mask(pixels, rgb).sum() > 200, f"no {verdict!r} cell background in the page"


def test_a_missing_browser_skips_unless_it_is_required(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.delenv(REQUIRE, raising=False)
    with pytest.raises(pytest.skip.Exception, match="apt-get install chromium"):
        _browser()
    monkeypatch.setenv(REQUIRE, "1")
    with pytest.raises(pytest.fail.Exception, match="SYMNAV_REQUIRE_BROWSER=1 requires"):
        _browser()
