"""Run folder files read back as input: every bad best.yaml, history.csv or checkpoint.npz
gives one RunFileError with a one-line message, never a traceback (app/runs/run_folder.py)."""

from __future__ import annotations

import dataclasses
import io
import math
import os
import re
import threading
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from symnav.agents.episode import EpisodeParams
from symnav.agents.network import NetworkSpec
from symnav.app.replay.controller import ControllerError, load_controller
from symnav.app.runs.best_file import ADDED_FIELDS, MAX_BEST_BYTES, SavedController, read_best
from symnav.app.runs.checkpoint import check_checkpoint, read_checkpoint, write_checkpoint
from symnav.app.runs.history import HISTORY_HEADER, HistoryRow, read_history, write_history
from symnav.app.runs.provenance import track_sha256
from symnav.app.runs.run_folder import RunFileError
from symnav.app.setup.build import load_track
from symnav.physics.sensors import SensorSpec
from symnav.physics.vehicle import VehicleParams
from symnav.tracks.infra.located_yaml import SourceError
from symnav.tracks.model import ParamError

HEADER = ",".join(HISTORY_HEADER)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, train_tiny_run) -> Path:
    return train_tiny_run(tmp_path_factory.mktemp("run") / "run")


@pytest.fixture(scope="module")
def best_doc(run_dir) -> dict:
    return yaml.safe_load((run_dir / "best.yaml").read_text(encoding="utf-8"))


def _raises(call, *args) -> str:
    """The one-line message of the RunFileError `call(*args)` raises."""
    with pytest.raises(RunFileError) as info:
        call(*args)
    assert type(info.value) is RunFileError
    assert isinstance(info.value, SourceError)
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message
    return message


# ---------------------------------------------------------------- best.yaml


def _write_best(tmp_path: Path, doc: dict) -> tuple[Path, str]:
    path = tmp_path / "best.yaml"
    text = yaml.safe_dump(doc, sort_keys=False, width=120)
    path.write_text(text, encoding="utf-8")
    return path, text


def _line(text: str, prefix: str) -> int:
    """1-based number of the only line that starts with `prefix`."""
    found = [n for n, line in enumerate(text.splitlines(), 1) if line.startswith(prefix)]
    assert len(found) == 1, (prefix, found)
    return found[0]


def _with(best_doc: dict, path: tuple, value) -> dict:
    """A deep copy of `best_doc` with the value at `path` replaced, or deleted for `...`."""
    doc = yaml.safe_load(yaml.safe_dump(best_doc, sort_keys=False))
    *parents, last = path
    holder = doc
    for part in parents:
        holder = holder[part]
    if value is ...:
        del holder[last]
    else:
        holder[last] = value
    return doc


def _gene_line(text: str, i: int) -> int:
    return _line(text, "genes:") + 1 + i


def _domain_message(cls, base: dict, field: str, value) -> str | None:
    """What the domain class says of `field` = `value` (None when it accepts it)."""
    try:
        cls(**{**base, field: value})
    except ParamError as exc:
        assert exc.name == field
        return exc.message
    return None


def test_a_real_best_yaml_loads_as_it_always_did(run_dir, best_doc):
    """The happy path: every field as the plain reading of the YAML gives it."""
    saved = read_best(run_dir / "best.yaml")
    doc, net, noise = best_doc, best_doc["network"], best_doc["noise_seed"]
    expected = SavedController(
        genes=np.asarray(doc["genes"], dtype=float),
        network=NetworkSpec(tuple(net["layers"]), net["kind"], net["bias"]),
        sensor=SensorSpec(**doc["sensor"]),
        vehicle=VehicleParams(**doc["vehicle"]),
        episode=EpisodeParams(**doc["episode"]),
        track_name=doc["track"]["name"],
        track_source=doc["track"]["source"],
        generation=doc["generation"],
        noise_entropy=noise["entropy"],
        noise_spawn_key=tuple(noise["spawn_key"]),
        fitness=doc["fitness"],
        provenance=doc["provenance"],
    )
    np.testing.assert_array_equal(saved.genes, expected.genes)
    assert saved.genes.dtype == np.float64 and saved.genes.shape == (saved.network.n_genes,)
    assert dataclasses.replace(saved, genes=None) == dataclasses.replace(expected, genes=None)
    assert type(saved.sensor.beams) is int and type(saved.generation) is int
    assert type(saved.vehicle.speed) is float and type(saved.fitness) is float
    controller = load_controller(run_dir)
    np.testing.assert_array_equal(controller.genes, saved.genes)
    assert controller.setup.sensor == saved.sensor and controller.generation == saved.generation


def test_optional_facts_may_be_absent(tmp_path, best_doc):
    doc = best_doc
    for key in ("generation", "fitness", "noise_seed", "provenance", "weights", "ticks"):
        doc = _with(doc, (key,), ...)
    saved = read_best(_write_best(tmp_path, doc)[0])
    assert saved.generation is None and math.isnan(saved.fitness)
    assert saved.noise_entropy is None and saved.noise_spawn_key == () and saved.provenance is None


def test_nan_and_inf_genes_are_refused_with_their_index(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("genes", 3), float("nan")))
    line = _gene_line(text, 3)
    assert (
        _raises(read_best, path) == f"{path}:{line}:3: genes[3]: expected a finite number (got nan)"
    )
    path, text = _write_best(tmp_path, _with(best_doc, ("genes", 0), float("-inf")))
    line = _gene_line(text, 0)
    assert (
        _raises(read_best, path)
        == f"{path}:{line}:3: genes[0]: expected a finite number (got -inf)"
    )


def test_a_gene_that_is_not_a_number(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("genes", 5), True))
    line = _gene_line(text, 5)
    assert _raises(read_best, path) == f"{path}:{line}:3: genes[5]: expected a number (got True)"


def test_too_few_genes(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("genes",), best_doc["genes"][:-1]))
    line = _line(text, "genes:") + 1
    assert _raises(read_best, path) == (
        f"{path}:{line}:1: genes: expected 32 genes, the chromosome of a symmetric network "
        "[7, 8, 2] (got 31)"
    )


def test_layers_that_do_not_match_the_beams(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("network", "layers"), [9, 8, 2]))
    line = _line(text, "  layers:") + 1
    assert _raises(read_best, path) == (
        f"{path}:{line}:3: network.layers: the first layer must be 7, one input a beam "
        "(got layers [9, 8, 2])"
    )


def test_one_output_neuron(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("network", "layers"), [7, 8, 1]))
    line = _line(text, "  layers:") + 1
    assert _raises(read_best, path) == (
        f"{path}:{line}:3: network.layers: the last layer must be 2, the two steering outputs "
        "(got layers [7, 8, 1])"
    )


def test_a_network_rule_is_located_at_its_field(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("network", "bias"), True))
    line = _line(text, "  bias:")
    message = _raises(read_best, path)
    assert message.startswith(f"{path}:{line}:9: network.bias: a symmetric network has no biases")


def test_negative_noise_entropy(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("noise_seed", "entropy"), -1))
    line = _line(text, "  entropy:")
    assert (
        _raises(read_best, path) == f"{path}:{line}:12: noise_seed.entropy: must be >= 0 (got -1)"
    )


def test_a_negative_spawn_key_entry(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("noise_seed", "spawn_key", 1), -2))
    line = _line(text, "  spawn_key:") + 2
    assert _raises(read_best, path) == (
        f"{path}:{line}:5: noise_seed.spawn_key[1]: must be >= 0 (got -2)"
    )


def test_a_non_integer_max_ticks(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("episode", "max_ticks"), 150.5))
    line = _line(text, "  max_ticks:")
    assert _raises(read_best, path) == (
        f"{path}:{line}:14: episode.max_ticks: expected a whole number (got 150.5)"
    )


def test_a_whole_float_counts_as_a_whole_number(tmp_path, best_doc):
    path, _ = _write_best(tmp_path, _with(best_doc, ("episode", "max_ticks"), 150.0))
    episode = read_best(path).episode
    assert episode.max_ticks == 150 and type(episode.max_ticks) is int


@pytest.mark.parametrize("value", [1e-9, 0.0, -5.0])
def test_sensor_max_range_follows_the_domain_rule(tmp_path, best_doc, value):
    """Whatever SensorSpec says of max_range, read_best says at sensor.max_range."""
    path, text = _write_best(tmp_path, _with(best_doc, ("sensor", "max_range"), value))
    rule = _domain_message(SensorSpec, best_doc["sensor"], "max_range", value)
    if rule is None:
        assert read_best(path).sensor.max_range == value
        return
    line = _line(text, "  max_range:")
    assert _raises(read_best, path) == f"{path}:{line}:14: sensor.max_range: {rule}"


def test_a_vehicle_rule_is_located_at_its_field(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("vehicle", "max_steer_deg"), 95.0))
    rule = _domain_message(VehicleParams, best_doc["vehicle"], "max_steer_deg", 95.0)
    line = _line(text, "  max_steer_deg:")
    assert _raises(read_best, path) == f"{path}:{line}:18: vehicle.max_steer_deg: {rule}"


def test_a_bool_is_not_a_number(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("vehicle", "speed"), True))
    line = _line(text, "  speed:")
    assert (
        _raises(read_best, path) == f"{path}:{line}:10: vehicle.speed: expected a number (got True)"
    )


def test_an_unknown_key_is_refused_at_the_key(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("sensor", "colour"), "red"))
    line = _line(text, "  colour:")
    allowed = ", ".join(f.name for f in dataclasses.fields(SensorSpec))
    assert _raises(read_best, path) == (
        f"{path}:{line}:3: sensor.colour: unknown key (allowed: {allowed})"
    )


def test_a_missing_key_is_refused_at_its_section(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("episode", "stall_ticks"), ...))
    line = _line(text, "episode:") + 1
    allowed = ", ".join(
        f.name for f in dataclasses.fields(EpisodeParams) if f.name not in ADDED_FIELDS
    )
    assert _raises(read_best, path) == (
        f"{path}:{line}:3: episode.stall_ticks: missing (required: {allowed})"
    )


def test_a_missing_section(tmp_path, best_doc):
    path, _ = _write_best(tmp_path, _with(best_doc, ("vehicle",), ...))
    assert _raises(read_best, path) == (
        f"{path}:1:1: vehicle: missing (required: format, network, sensor, vehicle, episode, track)"
    )


def test_an_unsupported_format(tmp_path, best_doc):
    path, _ = _write_best(tmp_path, _with(best_doc, ("format",), 2))
    assert _raises(read_best, path) == (
        f"{path}:1:9: format: unsupported format; this symnav reads 1 (got 2)"
    )


def test_a_track_without_a_name(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("track", "name"), ""))
    line = _line(text, "  name:")
    assert _raises(read_best, path) == (
        f"{path}:{line}:9: track.name: expected a non-empty string (got '')"
    )


def test_generation_zero(tmp_path, best_doc):
    path, text = _write_best(tmp_path, _with(best_doc, ("generation",), 0))
    line = _line(text, "generation:")
    assert _raises(read_best, path) == f"{path}:{line}:13: generation: must be >= 1 (got 0)"


def test_a_document_that_is_not_a_mapping(tmp_path):
    path = tmp_path / "best.yaml"
    path.write_text("- 1\n- 2\n", encoding="utf-8")
    assert _raises(read_best, path) == (
        f"{path}:1:1: expected a symnav best.yaml, a mapping (got [1, 2])"
    )
    path.write_text("", encoding="utf-8")
    assert _raises(read_best, path) == (
        f"{path}:1:1: expected a symnav best.yaml (got an empty document)"
    )


def test_a_missing_file(tmp_path):
    path = tmp_path / "best.yaml"
    assert _raises(read_best, path) == f"{path}: cannot read: the file does not exist"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX named pipes")
def test_a_fifo_is_refused_without_hanging(tmp_path):
    path = tmp_path / "best.yaml"
    os.mkfifo(path)
    result: list[str] = []

    def read() -> None:
        try:
            read_best(path)
        except RunFileError as exc:
            result.append(str(exc))

    worker = threading.Thread(target=read, daemon=True)
    worker.start()
    worker.join(timeout=10)
    assert not worker.is_alive(), "reading a FIFO hung"
    assert result == [f"{path}: is a FIFO (named pipe), not a file"]


def test_a_folder_is_refused(tmp_path):
    assert _raises(read_best, tmp_path) == f"{tmp_path}: is a folder, not a file"


def test_a_file_beyond_the_size_cap_is_refused_unread(tmp_path):
    path = tmp_path / "best.yaml"
    with open(path, "wb") as fh:
        fh.truncate(MAX_BEST_BYTES + 1)  # sparse: nothing is written or read
    assert _raises(read_best, path) == (
        f"{path}: is {MAX_BEST_BYTES + 1} bytes, more than the limit of {MAX_BEST_BYTES}"
    )


def test_latin1_bytes_are_refused(tmp_path, run_dir):
    path = tmp_path / "best.yaml"
    text = (run_dir / "best.yaml").read_text(encoding="utf-8")
    path.write_bytes(text.replace("  name: map1", "  name: caf\xe9").encode("latin-1"))
    line = _line(text, "  name: map1")
    assert _raises(read_best, path) == f"{path}:{line}:12: not UTF-8 text (byte 0xe9)"


def test_a_nul_byte_is_refused(tmp_path, run_dir):
    path = tmp_path / "best.yaml"
    text = (run_dir / "best.yaml").read_text(encoding="utf-8")
    path.write_text(text.replace("  kind: symmetric", "  kind: sym\0metric"), encoding="utf-8")
    line = _line(text, "  kind: symmetric")
    assert _raises(read_best, path) == (
        f"{path}:{line}:12: contains a NUL byte; a text file has none"
    )


def test_deep_nesting_is_refused(tmp_path):
    path = tmp_path / "best.yaml"
    path.write_text("[" * 1000 + "]" * 1000, encoding="utf-8")
    assert _raises(read_best, path) == (f"{path}:1:65: nested more than 64 levels deep")


def test_load_controller_passes_run_file_errors_through(tmp_path, best_doc):
    with pytest.raises(ControllerError, match=r": no best.yaml in this run folder$"):
        load_controller(tmp_path)
    path, text = _write_best(tmp_path, _with(best_doc, ("genes", 2), float("inf")))
    line = _gene_line(text, 2)
    assert _raises(load_controller, path) == (
        f"{path}:{line}:3: genes[2]: expected a finite number (got inf)"
    )
    assert _raises(load_controller, tmp_path) == _raises(load_controller, path)


# ---------------------------------------------------------------- history.csv


def _write_history_text(tmp_path: Path, text: str | bytes) -> Path:
    path = tmp_path / "history.csv"
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    return path


ROWS = [
    "1,10.5,5.0,4.0,0.25,0,0.0,4000,0.507",
    "2,12.0,6.5,5.0,0.5,1,0.9,5210,0.036",
    "3,12.0,7.0,5.5,0.5,1,,,0.040",
]


def test_history_round_trip(tmp_path):
    rows = [
        HistoryRow(
            g, 10.0 * g, 5.0 * g, 4.0, 0.25 * g, g == 2, 0.5, None if g == 2 else 99 * g,
            {1: 0.0, 2: 0.9, 3: None}[g],
        )
        for g in (1, 2, 3)
    ]  # fmt: skip
    write_history(tmp_path / "history.csv", rows)
    assert read_history(tmp_path / "history.csv") == rows
    lines = (tmp_path / "history.csv").read_text().splitlines()
    assert lines[2] == "2,20.0,10.0,4.0,0.5,1,0.9,,0.500"
    assert lines[3] == "3,30.0,15.0,4.0,0.75,0,,297,0.500"


def test_a_history_without_success_rate_reads_with_none(tmp_path):
    older = HEADER.replace(",success_rate", "")
    path = _write_history_text(tmp_path, older + "\n1,10.5,5.0,4.0,0.25,1,4000,0.507\n")
    assert read_history(path) == [HistoryRow(1, 10.5, 5.0, 4.0, 0.25, True, 0.507, 4000, None)]


def test_a_history_without_car_ticks_reads_with_none(tmp_path):
    old = "generation,best_fitness,mean_fitness,median_fitness,best_progress,success,seconds"
    path = _write_history_text(tmp_path, old + "\n1,10.5,5.0,4.0,0.25,0,0.507\n")
    assert read_history(path) == [HistoryRow(1, 10.5, 5.0, 4.0, 0.25, False, 0.507, None)]
    path = _write_history_text(tmp_path, old + "\n" + ROWS[0] + "\n")
    assert _raises(read_history, path) == (
        f"{path}:2:1: expected 7 comma-separated values, {old} (got 9: '{ROWS[0]}')"
    )


def test_a_real_history_counts_its_car_ticks(run_dir):
    rows = read_history(run_dir / "history.csv")
    assert all(r.car_ticks is not None and r.car_ticks > 0 for r in rows)


def test_a_real_history_reads(run_dir):
    rows = read_history(run_dir / "history.csv")
    assert [r.generation for r in rows] == [1, 2]


def test_an_empty_history(tmp_path):
    path = _write_history_text(tmp_path, "")
    assert _raises(read_history, path) == f"{path}: is empty; expected the header line {HEADER}"


def test_a_history_of_only_the_header_holds_no_rows(tmp_path):
    assert read_history(_write_history_text(tmp_path, HEADER + "\n")) == []
    assert read_history(_write_history_text(tmp_path, HEADER)) == []


def test_crlf_line_ends_are_read(tmp_path):
    path = _write_history_text(tmp_path, "\r\n".join([HEADER, *ROWS]) + "\r\n")
    assert [r.generation for r in read_history(path)] == [1, 2, 3]


def test_a_nul_damaged_history(tmp_path):
    text = "\n".join([HEADER, ROWS[0], ROWS[1].replace("12.0", "1\0.0", 1)]) + "\n"
    path = _write_history_text(tmp_path, text)
    assert _raises(read_history, path) == f"{path}:3:4: contains a NUL byte; a text file has none"


def test_a_duplicated_row(tmp_path):
    path = _write_history_text(tmp_path, "\n".join([HEADER, ROWS[0], ROWS[1], ROWS[1]]) + "\n")
    assert _raises(read_history, path) == (
        f"{path}:4:1: generation: expected 3, the next generation (got 2; generations run "
        "1, 2, 3, ... without a gap or repeat)"
    )


def test_a_gap(tmp_path):
    path = _write_history_text(tmp_path, "\n".join([HEADER, ROWS[0], ROWS[2]]) + "\n")
    assert _raises(read_history, path) == (
        f"{path}:3:1: generation: expected 2, the next generation (got 3; generations run "
        "1, 2, 3, ... without a gap or repeat)"
    )


def test_a_history_that_does_not_start_at_1(tmp_path):
    path = _write_history_text(tmp_path, "\n".join([HEADER, ROWS[1]]) + "\n")
    assert _raises(read_history, path) == (
        f"{path}:2:1: generation: expected 1, the first generation (got 2; generations run "
        "1, 2, 3, ... without a gap or repeat)"
    )


def test_a_wrong_header(tmp_path):
    path = _write_history_text(tmp_path, "gen,best\n" + ROWS[0] + "\n")
    assert _raises(read_history, path) == (
        f"{path}:1:1: expected the header line {HEADER} (got 'gen,best')"
    )


def test_a_non_number(tmp_path):
    path = _write_history_text(tmp_path, "\n".join([HEADER, ROWS[0].replace("10.5", "abc")]))
    assert _raises(read_history, path) == f"{path}:2:3: best_fitness: expected a number (got 'abc')"


@pytest.mark.parametrize(
    ("row", "message"),
    [
        (
            "1,10.5,nan,4.0,0.25,0,0,9,0.5",
            "2:8: mean_fitness: expected a finite number (got 'nan')",
        ),
        ("1,10.5,5.0,4.0,0.25,0,0,9,-1.000", "2:27: seconds: must be >= 0 [s] (got '-1.000')"),
        ("1,10.5,5.0,4.0,0.25,yes,0,9,0.5", "2:21: success: expected 0 or 1 (got 'yes')"),
        ("1.0,10.5,5.0,4.0,0.25,0,0,9,0.5", "2:1: generation: expected a whole number (got '1.0')"),
        (
            "1,10.5,5.0,4.0,0.25,0,0,-9,0.5",
            "2:25: car_ticks: must be >= 0 (got '-9')",
        ),
        (
            "1,10.5,5.0,4.0,0.25,0,1.5,9,0.5",
            "2:23: success_rate: must be <= 1 (got '1.5')",
        ),
        (
            "1,10.5,5.0,4.0,0.25,0,nan,9,0.5",
            "2:23: success_rate: expected a finite number (got 'nan')",
        ),
        (
            "1,10.5,5.0,4.0,0.25,0,0.5",
            f"2:1: expected 9 comma-separated values, {HEADER} "
            "(got 7: '1,10.5,5.0,4.0,0.25,0,0.5')",
        ),
    ],
)
def test_bad_history_values(tmp_path, row, message):
    path = _write_history_text(tmp_path, HEADER + "\n" + row + "\n")
    assert _raises(read_history, path) == f"{path}:{message}"


# ---------------------------------------------------------------- checkpoint.npz


def _arrays(folder: Path) -> dict[str, np.ndarray]:
    with np.load(folder / "checkpoint.npz", allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


def _save(folder: Path, arrays: dict) -> Path:
    folder.mkdir(exist_ok=True)
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    (folder / "checkpoint.npz").write_bytes(buffer.getvalue())
    return folder / "checkpoint.npz"


def _damaged(tmp_path: Path, data: bytes) -> tuple[Path, Path]:
    folder = tmp_path / "cp"
    folder.mkdir(exist_ok=True)
    (folder / "checkpoint.npz").write_bytes(data)
    return folder, folder / "checkpoint.npz"


def test_a_real_checkpoint_reads(run_dir):
    cp = read_checkpoint(run_dir)
    assert cp.generation == 2 and cp.population.shape == (12, 32)
    assert cp.leaders.genes.shape == (2, 32) and cp.seed_entropy == 1
    config = (run_dir / "config.yaml").read_text(encoding="utf-8")
    assert cp.config_text is not None and config.endswith(cp.config_text)  # below its header
    assert cp.track_sha256 == track_sha256(load_track("map1", VehicleParams()))


def test_checkpoint_round_trip_with_config_and_track_hash(tmp_path, run_dir):
    old = read_checkpoint(run_dir)
    sha = "ab" * 32
    cp = dataclasses.replace(old, config_text="run:\n  seed: 1  # é\n", track_sha256=sha)
    write_checkpoint(tmp_path, cp)
    back = read_checkpoint(tmp_path)
    assert back.config_text == cp.config_text and back.track_sha256 == sha
    np.testing.assert_array_equal(back.population, old.population)
    np.testing.assert_array_equal(back.leaders.individual, old.leaders.individual)
    assert (back.generation, back.seed_entropy) == (old.generation, old.seed_entropy)


def test_a_truncated_checkpoint(tmp_path, run_dir):
    raw = (run_dir / "checkpoint.npz").read_bytes()
    folder, path = _damaged(tmp_path, raw[: len(raw) // 2])
    assert _raises(read_checkpoint, folder) == (
        f"{path}: damaged (BadZipFile: File is not a zip file)"
    )


def test_an_empty_checkpoint(tmp_path):
    folder, path = _damaged(tmp_path, b"")
    assert _raises(read_checkpoint, folder) == f"{path}: damaged (the file is empty)"


def test_a_bit_flipped_checkpoint(tmp_path, run_dir):
    raw = bytearray((run_dir / "checkpoint.npz").read_bytes())
    with zipfile.ZipFile(run_dir / "checkpoint.npz") as archive:  # a byte of the population
        member = archive.getinfo("population.npy")
    raw[member.header_offset + 30 + len(member.filename) + member.file_size // 2] ^= 0x10
    folder, path = _damaged(tmp_path, bytes(raw))
    assert _raises(read_checkpoint, folder) == (
        f"{path}: damaged (BadZipFile: Bad CRC-32 for file 'population.npy')"
    )


@pytest.mark.slow
def test_every_single_bit_flip_is_read_or_refused(tmp_path, run_dir):
    """No flip of any bit in the first and last bytes (zip headers, central directory) lets
    an exception other than RunFileError escape."""
    raw = (run_dir / "checkpoint.npz").read_bytes()
    positions = [*range(0, 200), *range(len(raw) - 500, len(raw))]
    for position in positions:
        for bit in (0, 3, 6):
            flipped = bytearray(raw)
            flipped[position] ^= 1 << bit
            folder, _ = _damaged(tmp_path, bytes(flipped))
            try:
                read_checkpoint(folder)
            except RunFileError as exc:
                assert "\n" not in str(exc)


def test_a_checkpoint_that_is_not_an_archive(tmp_path):
    buffer = io.BytesIO()
    np.save(buffer, np.arange(3))
    folder, path = _damaged(tmp_path, buffer.getvalue())
    assert _raises(read_checkpoint, folder) == (
        f"{path}: damaged (not a .npz archive; it begins b'\\x93NUMPY\\x01\\x00')"
    )


def test_an_array_of_the_wrong_shape(tmp_path, run_dir):
    arrays = _arrays(run_dir)
    path = _save(tmp_path / "cp", {**arrays, "population": arrays["population"][0]})
    assert _raises(read_checkpoint, path.parent) == (
        f"{path}: population: expected a 2-D array of floats (P, G) (got shape (32,) of float64)"
    )
    path = _save(tmp_path / "cp", {**arrays, "fitness": arrays["fitness"][:5]})
    assert _raises(read_checkpoint, path.parent) == (
        f"{path}: fitness: expected (12,) floats, one per individual of population "
        "(got shape (5,) of float64)"
    )
    path = _save(tmp_path / "cp", {**arrays, "leader_genes": arrays["leader_genes"][:, :4]})
    assert _raises(read_checkpoint, path.parent) == (
        f"{path}: leader_genes: expected (2, 32) floats, one a generation (generation is 2), "
        "of population's 32 genes (got shape (2, 4) of float64)"
    )


def test_generation_zero_in_a_checkpoint(tmp_path, run_dir):
    path = _save(tmp_path / "cp", {**_arrays(run_dir), "generation": np.int64(0)})
    assert _raises(read_checkpoint, path.parent) == f"{path}: generation: must be >= 1 (got 0)"


def test_a_float_generation(tmp_path, run_dir):
    path = _save(tmp_path / "cp", {**_arrays(run_dir), "generation": np.float64(2.0)})
    assert _raises(read_checkpoint, path.parent) == (
        f"{path}: generation: expected a whole number (got shape () of float64)"
    )


def test_non_finite_genes_in_a_checkpoint(tmp_path, run_dir):
    arrays = _arrays(run_dir)
    population = arrays["population"].copy()
    population[3, 7] = np.nan
    path = _save(tmp_path / "cp", {**arrays, "population": population})
    assert _raises(read_checkpoint, path.parent) == (
        f"{path}: population: expected finite genes (got nan at [3, 7])"
    )


@pytest.mark.parametrize("name", ["fitness", "leader_fitness"])
@pytest.mark.parametrize(
    ("where", "bad"), [([0], np.nan), ([2, 5], np.nan), (slice(None), np.nan), ([1], np.inf)]
)
def test_non_finite_fitness_in_a_checkpoint(tmp_path, run_dir, name, where, bad):
    arrays = _arrays(run_dir)
    fitness = arrays[name].copy()
    fitness[where if fitness.size > 5 else [0]] = bad  # (leader_fitness: one a generation)
    path = _save(tmp_path / "cp", {**arrays, name: fitness})
    first = int(np.argmax(~np.isfinite(fitness)))
    assert _raises(read_checkpoint, path.parent) == (
        f"{path}: {name}: expected finite numbers (got {bad!r} at [{first}])"
    )


def test_two_arrays_of_one_name_in_a_checkpoint(tmp_path, run_dir):
    import warnings
    import zipfile

    arrays = _arrays(run_dir)
    path = _save(tmp_path / "cp", arrays)
    forged = io.BytesIO()
    np.save(forged, arrays["fitness"] + 1000.0)
    with warnings.catch_warnings(), zipfile.ZipFile(path, "a") as archive:
        warnings.simplefilter("ignore")  # zipfile warns of the duplicate name it writes
        archive.writestr("fitness.npy", forged.getvalue())
    assert _raises(read_checkpoint, path.parent) == (
        f"{path}: damaged (two arrays named 'fitness')"
    )


def test_a_leader_outside_the_population(tmp_path, run_dir):
    arrays = _arrays(run_dir)
    path = _save(tmp_path / "cp", {**arrays, "leader_individual": np.array([0, 12])})
    assert _raises(read_checkpoint, path.parent) == (
        f"{path}: leader_individual: must be in [0, 12), an individual of the population "
        "(got 12 at 1)"
    )


def test_a_bad_seed_entropy(tmp_path, run_dir):
    path = _save(tmp_path / "cp", {**_arrays(run_dir), "seed_entropy": np.str_("-1")})
    assert _raises(read_checkpoint, path.parent) == (
        f"{path}: seed_entropy: must be >= 0 (got '-1')"
    )


def test_a_missing_or_unknown_array(tmp_path, run_dir):
    arrays = _arrays(run_dir)
    del arrays["fitness"]
    path = _save(tmp_path / "cp", arrays)
    assert _raises(read_checkpoint, path.parent) == f"{path}: damaged (no fitness array)"
    path = _save(tmp_path / "cp", {**_arrays(run_dir), "extra": np.zeros(2)})
    assert re.fullmatch(
        re.escape(f"{path}: unknown array 'extra' (known: generation, population, ") + ".*\\)",
        _raises(read_checkpoint, path.parent),
    )


def test_an_object_array_is_never_unpickled(tmp_path, run_dir):
    arrays = _arrays(run_dir)
    buffer = io.BytesIO()
    np.savez(buffer, **{**arrays, "population": np.array([{"a": 1}], dtype=object)})
    folder, path = _damaged(tmp_path, buffer.getvalue())
    assert _raises(read_checkpoint, folder) == (
        f"{path}: damaged (population.npy holds Python objects, which are never loaded)"
    )


def test_an_array_header_claiming_more_data_than_it_holds(tmp_path, run_dir):
    """A header saying (10**12,) floats is refused before anything is allocated."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
    )
    member = header.getvalue() + b"\0" * 16  # the magic, the header and 2 floats
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        zf.writestr("population.npy", member)
    folder, path = _damaged(tmp_path, buffer.getvalue())
    assert _raises(read_checkpoint, folder) == (
        f"{path}: damaged (population.npy claims 8000000000000 bytes of data but holds "
        f"{len(member)})"
    )


def test_check_checkpoint_names_what_changed(run_dir):
    cp = read_checkpoint(run_dir)
    path = run_dir / "checkpoint.npz"
    check_checkpoint(cp, 12, 32, path)  # the size the config needs: nothing raised
    assert _raises(check_checkpoint, cp, 200, 32, path) == (
        f"{path}: holds a population of 12 x 32 genes; config.yaml needs 200 x 32 "
        "(ga.population changed since the run began)"
    )
    assert _raises(check_checkpoint, cp, 12, 104, path) == (
        f"{path}: holds a population of 12 x 32 genes; config.yaml needs 12 x 104 "
        "(the network (sensor.beams or network.*) changed since the run began)"
    )


def test_a_best_yaml_older_than_the_tick_cap_factor_reads_with_its_default(tmp_path, best_doc):
    episode = dict(best_doc["episode"])
    del episode["tick_cap_factor"]
    path, _ = _write_best(tmp_path, {**best_doc, "episode": episode})
    saved = read_best(path)
    assert saved.episode.tick_cap_factor == EpisodeParams.tick_cap_factor
    assert saved.episode.max_ticks == best_doc["episode"]["max_ticks"]


def test_an_anchor_or_alias_in_best_yaml_is_refused_at_once(tmp_path, run_dir):
    """symnav never writes one, and a few nested aliases would expand to millions of values."""
    text = (run_dir / "best.yaml").read_text(encoding="utf-8")
    levels = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    levels += [f"{n}: &{n} [{', '.join([f'*{p}'] * 10)}]" for p, n in zip("abcde", "bcdef")]
    path = tmp_path / "best.yaml"
    path.write_text(text + "\n".join(levels) + "\n", encoding="utf-8")
    line = len(text.splitlines()) + 1
    assert _raises(read_best, path) == (
        f"{path}:{line}:4: an anchor or alias (& or *): this file never holds one"
    )


def test_best_yaml_keeps_the_weights_of_a_small_network_and_only_the_genes_of_a_big_one(
    tmp_path, run_dir
):
    from symnav.app.runs.best_file import MAX_WRITTEN_WEIGHTS, best_document
    from symnav.app.setup.build import build_setup
    from symnav.app.setup.config import load_config, vehicle_params

    for hidden, kept in (("8", True), ("1024,100", False)):  # 25 x 1024 + 1024 x 100 + 100 x 2
        config = load_config(None, [f"network.hidden=[{hidden}]"])
        setup = build_setup(config, load_track("map1", vehicle_params(config)))
        genes = np.linspace(-1, 1, setup.network.n_genes)
        doc = best_document(setup, genes, {})
        count = sum(w[0].size for w in setup.network.expand(genes[None, :]).matrices)
        assert ("weights" in doc) is kept and ("weights_omitted" in doc) is (not kept)
        assert (count <= MAX_WRITTEN_WEIGHTS) is kept
        path = tmp_path / f"best-{kept}.yaml"
        path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
        assert read_best(path).genes.tolist() == genes.tolist()
    assert doc["weights_omitted"].startswith(f"{count} weights, more than {MAX_WRITTEN_WEIGHTS}")
