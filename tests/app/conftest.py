"""Fixtures of the app tests: tiny training runs on map6, and the head of a report model."""

from __future__ import annotations

from typing import Any

import pytest


@pytest.fixture
def tiny_options() -> list[str]:
    """`train` options of a tiny, quiet run: 12 cars, 7 beams, short episodes, no recording.

    A test module overrides this fixture to add its own options (the GA's tournament size,
    the optimizer); `train_map6` then trains with those."""
    return [
        "--set", "ga.population=12",
        "--set", "sensor.beams=7",
        "--set", "episode.max_ticks=120",
        "--set", "episode.stall_ticks=40",
        "--no-record", "-q",
    ]  # fmt: skip


@pytest.fixture
def train_map6(tmp_path, tiny_options):
    """`train_map6(name, *extra) -> (status, folder)`: `symnav train` on map6, seed 3, with
    `tiny_options` then `extra`, into tmp_path / name."""
    from symnav.app.cli.main import main

    def train(name: str, *extra: str):
        out = tmp_path / name
        argv = ["train", "--track", "map6", "--seed", "3", "--out", str(out), *tiny_options]
        return main([*argv, *extra]), out

    return train


@pytest.fixture
def report_facts() -> dict[str, Any]:
    """The head of a report model: the suite, its title, when and how it ran, the machine
    (a fresh dict each time)."""
    return {
        "suite": "quick",
        "title": "symnav reproduction: quick suite",
        "created": "2026-12-15T16:00:00+00:00",
        "command": "symnav reproduce --suite quick --out runs/quick",
        "wall_seconds": 61.2,
        "machine": {"cores": 2, "backend": "local", "jobs": 2, "symnav": "0.1.0"},
    }
