"""best.yaml's two ways of holding the genes: numbers up to MAX_TEXT_GENES, base64 above;
and its bounds: every file symnav writes is within MAX_BEST_NODES."""

from __future__ import annotations

import base64
from pathlib import Path

import numpy as np
import pytest
import yaml

from symnav.app.runs.best_file import (
    GENES_BASE64,
    MAX_BEST_NODES,
    MAX_TEXT_GENES,
    MAX_WRITTEN_WEIGHTS,
    read_best,
    write_best,
)
from symnav.app.runs.run_folder import RunFileError
from symnav.app.setup.build import build_setup, load_track
from symnav.app.setup.config import load_config, vehicle_params


def _setup(hidden: str, kind: str = "symmetric"):
    config = load_config(None, [f"network.hidden=[{hidden}]", f"network.kind={kind}"])
    return build_setup(config, load_track("map1", vehicle_params(config)))


def _nodes(text: str) -> int:
    """Every key and value of a YAML text (what located_yaml counts)."""
    events = (yaml.ScalarEvent, yaml.SequenceStartEvent, yaml.MappingStartEvent)
    return sum(isinstance(e, events) for e in yaml.parse(text, Loader=yaml.CSafeLoader))


def _message(path: Path) -> str:
    with pytest.raises(RunFileError) as info:
        read_best(path)
    return str(info.value)


@pytest.fixture(scope="module")
def big(tmp_path_factory) -> tuple[Path, np.ndarray]:
    """A best.yaml of a network with more genes than MAX_TEXT_GENES (25 x 300 x 300 x 2)."""
    setup = _setup("300,300")
    assert setup.network.n_genes > MAX_TEXT_GENES
    genes = np.random.default_rng(3).normal(0.0, 1.0, setup.network.n_genes)
    genes[:3] = [5e-324, -0.0, 1.7976931348623157e308]  # subnormal, signed zero, the largest
    path = tmp_path_factory.mktemp("big") / "best.yaml"
    write_best(path, setup, genes, {"generation": 1, "fitness": 1.0})
    return path, genes


def test_a_network_of_more_than_max_text_genes_writes_base64_and_reads_back_bit_identical(big):
    path, genes = big
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    assert "genes" not in doc and "weights" not in doc
    assert doc["genes_encoding"] == GENES_BASE64
    assert doc["weights_omitted"].endswith("NetworkSpec.expand(genes) gives them (docs/limits.md)")
    lines = doc["genes_base64"].splitlines()
    assert {len(line) for line in lines[:-1]} == {76}  # MIME lines, a literal block
    assert np.frombuffer(base64.b64decode(doc["genes_base64"]), "<f8").tobytes() == genes.tobytes()
    assert read_best(path).genes.tobytes() == genes.astype("<f8").tobytes()


def test_a_network_within_max_text_genes_writes_its_genes_as_numbers(tmp_path):
    setup = _setup("8")
    genes = np.linspace(-1.0, 1.0, setup.network.n_genes)
    path = tmp_path / "best.yaml"
    write_best(path, setup, genes, {})
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    assert doc["genes"] == genes.tolist() and "genes_base64" not in doc
    assert read_best(path).genes.tolist() == genes.tolist()


@pytest.mark.parametrize(
    ("hidden", "kind"),
    [("1024", "unconstrained"), ("150,160", "unconstrained"), ("150,150", "symmetric")],
)
def test_every_written_best_yaml_is_within_max_best_nodes(tmp_path, hidden, kind):
    """Networks at the edge of both text bounds: the file holds at most MAX_BEST_NODES."""
    setup = _setup(hidden, kind)
    genes = np.zeros(setup.network.n_genes)
    path = tmp_path / "best.yaml"
    write_best(path, setup, genes, {"generation": 1})
    text = path.read_text(encoding="utf-8")
    assert setup.network.n_genes <= MAX_TEXT_GENES
    assert ("weights" in yaml.safe_load(text)) is (_weights(setup) <= MAX_WRITTEN_WEIGHTS)
    assert _nodes(text) <= MAX_BEST_NODES
    assert read_best(path).genes.size == genes.size


def _weights(setup) -> int:
    weights = setup.network.expand(np.zeros((1, setup.network.n_genes)))
    return sum(w[0].size for w in weights.matrices)


def _edited(big, tmp_path: Path, old: str, new: str) -> Path:
    text = big[0].read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "best.yaml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


def _line(path: Path, start: str) -> int:
    lines = path.read_text(encoding="utf-8").splitlines()
    return next(i for i, line in enumerate(lines, 1) if line.startswith(start))


def test_genes_base64_that_is_not_base64_is_refused(big, tmp_path):
    path = _edited(big, tmp_path, "genes_base64: |\n  ", "genes_base64: |\n  !")
    line = _line(path, "genes_base64:")
    assert _message(path) == (
        f"{path}:{line}:15: genes_base64: expected base64 text (Only base64 data is allowed)"
    )


def test_genes_base64_of_a_wrong_length_is_refused(big, tmp_path):
    text, genes = big[0].read_text(encoding="utf-8"), big[1]
    body = yaml.safe_load(text)["genes_base64"]
    short = base64.b64encode(base64.b64decode(body)[:-4]).decode()  # half a gene short
    path = tmp_path / "best.yaml"
    path.write_text(text.replace(body.replace("\n", "\n  ").rstrip(" "), short + "\n"))
    assert _message(path).endswith(
        f"genes_base64: expected whole float64 genes, 8 bytes each (got {genes.size * 8 - 4} bytes)"
    )


def test_genes_base64_of_a_gene_too_few_and_of_a_nan_are_refused(big, tmp_path):
    path0, genes = big
    text = path0.read_text(encoding="utf-8")
    body = yaml.safe_load(text)["genes_base64"]
    written = body.replace("\n", "\n  ").rstrip(" ")
    for changed, expected in (
        (genes[:-1], f"expected {genes.size} genes, the chromosome of a symmetric network"),
        (np.where(np.arange(genes.size) == 7, np.nan, genes), "gene 7: expected a finite number"),
    ):
        encoded = base64.b64encode(changed.astype("<f8").tobytes()).decode()
        path = tmp_path / "best.yaml"
        path.write_text(text.replace(written, encoded + "\n"), encoding="utf-8")
        assert f"genes_base64: {expected}" in _message(path)


def test_genes_given_twice_or_not_at_all_are_refused(big, tmp_path):
    path = _edited(big, tmp_path, "genes_base64: |", "genes: [1.0]\ngenes_base64: |")
    line = _line(path, "genes_base64:")
    assert _message(path) == (
        f"{path}:{line}:1: genes_base64: a second copy of the genes: keep genes or this"
    )
    path = _edited(big, tmp_path, "genes_base64: |", "genes_encoded: |")
    assert "genes_encoded: unknown key" in _message(path)
    text = big[0].read_text(encoding="utf-8")
    head = text[: text.index("genes_encoding:")]
    path.write_text(head, encoding="utf-8")
    assert _message(path) == f"{path}:1:1: genes: missing (required: genes or genes_base64)"
