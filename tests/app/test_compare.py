"""`symnav compare`: a table over kinds and seeds; reruns reuse and continue runs."""

from __future__ import annotations

from symnav.app.cli import main
from symnav.app.run_folder import read_checkpoint, read_history

COMMON = [
    "--track",
    "map6",
    "--kinds",
    "symmetric",
    "--seeds",
    "2",
    "--workers",
    "1",
    "-q",
    "--set",
    "ga.population=12",
    "--set",
    "ga.tournament_size=3",
    "--set",
    "sensor.beams=7",
    "--set",
    "episode.max_ticks=120",
]


def test_table_and_reuse(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", *COMMON, "--generations", "2", "--out", str(out)]) == 0
    table = capsys.readouterr().out
    assert "| symmetric | 2 |" in table
    assert (out / "compare.csv").read_text().splitlines()[0] == (
        "kind,seed,generations_to_success,generations_run"
    )
    first = read_checkpoint(out / "symmetric-seed0")
    succeeded = any(r.success for r in read_history(out / "symmetric-seed0" / "history.csv"))
    stamp = (out / "symmetric-seed0" / "checkpoint.npz").stat().st_mtime_ns
    assert main(["compare", *COMMON, "--generations", "2", "--out", str(out)]) == 0
    assert (out / "symmetric-seed0" / "checkpoint.npz").stat().st_mtime_ns == stamp  # reused
    assert main(["compare", *COMMON, "--generations", "3", "--out", str(out)]) == 0
    later = read_checkpoint(out / "symmetric-seed0")
    assert later.generation == (first.generation if succeeded else 3)
    assert later.leaders.genes[: first.generation].tolist() == first.leaders.genes.tolist()


def test_another_configuration_in_the_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", *COMMON, "--generations", "1", "--out", str(out)]) == 0
    changed = [*COMMON, "--set", "ga.mutation_probability=0.2"]
    assert main(["compare", *changed, "--generations", "1", "--out", str(out)]) == 2
    assert "holds a run of another configuration" in capsys.readouterr().err


def test_every_seed_gets_the_generations_asked_for(tmp_path, capsys):
    """A finished seed's length never becomes the next seed's budget."""
    from symnav.app.config import load_config

    out = tmp_path / "cmp"
    # map1 with no tick cap: seed 0 succeeds at once, before the generations run out
    seeds = ["--seeds", "3", "--track", "map1", "--set", "episode.max_ticks=3000"]
    assert main(["compare", *COMMON, *seeds, "--generations", "5", "--out", str(out)]) == 0
    for seed in range(3):
        config = load_config(out / f"symmetric-seed{seed}" / "config.yaml")
        assert config.run.generations == 5 and config.run.seed == seed
    rows = (out / "compare.csv").read_text().splitlines()[1:]
    table = capsys.readouterr().out
    for row in rows:
        kind, seed, found, ran = row.split(",")
        assert int(ran) == (int(found) if found else 5)
        if not found:
            assert ">5" in table
