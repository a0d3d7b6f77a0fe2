"""`symnav bench --json`: a small smoke run prints every figure of the benchmark.

No timing assertions: rates only have to be positive and the readings of the pymunk path and
the batched kernel must agree with the naive loop.
"""

from __future__ import annotations

import json
import math

import pytest

from symnav.agents.episode import TICK_PARTS
from symnav.app.cli.main import main

pytestmark = pytest.mark.slow  # (pyproject.toml: what slow holds)

# The keys of the benchmark's JSON (extra keys are allowed).
EXPECTED = {
    "rays_per_s": {"naive", "pymunk", "batched"},
    "max_abs_diff_px": {"pymunk", "batched"},
    "generation_s": {"one_worker", "all_workers"},
    "workers": None,
    "car_ticks_per_s": {"pymunk", "batched"},
    "tick_parts_us": {"pymunk", "batched"},
    "env_steps_per_s": {"single", "sync_vector", "native_vector"},
    "worker_peak_rss_mb": None,
    "record_fps": None,
    "record_frames": None,
    "record_size": None,
    "record_mb": None,
}


def _bench(cars: int, capsys, monkeypatch, tmp_path, *extra: str) -> dict:
    monkeypatch.chdir(tmp_path)
    argv = ["bench", "--cars", str(cars), "--beams", "5", "--repeats", "1", "--workers", "1",
            *extra]  # fmt: skip
    code = main([*argv, "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


def _check(result: dict, cars: int) -> None:
    assert set(EXPECTED) <= set(result)
    for key, inner in EXPECTED.items():
        if inner is not None:
            assert set(result[key]) == inner, key
    assert result["workers"] == 1
    assert result["cars"] == cars and result["beams"] == 5
    assert result["record_size"] == [1160, 760] and result["record_frames"] > 20
    for name, diff in result["max_abs_diff_px"].items():
        assert 0.0 <= diff <= 1e-6, name
    rates = [
        *result["rays_per_s"].values(),
        *result["car_ticks_per_s"].values(),
        *result["generation_s"].values(),
        *result["env_steps_per_s"].values(),
        result["worker_peak_rss_mb"],
        result["record_fps"],
        result["record_mb"],
    ]
    assert all(isinstance(r, float) and math.isfinite(r) and r > 0 for r in rates), rates
    for name, parts in result["tick_parts_us"].items():  # every part, in the tick's order
        assert list(parts) == [*TICK_PARTS, "total"], name
        assert parts["total"] == sum(parts[p] for p in TICK_PARTS), name
        assert all(math.isfinite(us) and us > 0 for us in parts.values()), parts


def test_bench_json_small_run(capsys, monkeypatch, tmp_path):
    """Fewer cars than the default tournament size (10) still benchmark."""
    _check(_bench(8, capsys, monkeypatch, tmp_path), 8)


def test_bench_measures_the_track_given_and_films_outside_the_working_folder(
    capsys, monkeypatch, tmp_path
):
    from symnav.tracks import track_file

    result = _bench(8, capsys, monkeypatch, tmp_path, "--track", "map1")
    assert result["track"] == "map1"
    assert result["record_size"] == [int(v) for v in track_file.load("map1").size]
    assert list(tmp_path.iterdir()) == []  # nothing left in the working folder


def test_peak_memory_is_unavailable_without_the_resource_module(monkeypatch):
    import sys

    from symnav.app import bench

    assert isinstance(bench.children_peak_rss_mb(), float)
    monkeypatch.setitem(sys.modules, "resource", None)  # as on Windows: import fails
    assert bench.children_peak_rss_mb() is None
