"""`symnav compare`: a table over kinds and seeds; reruns reuse and continue runs."""

from __future__ import annotations

from symnav.app.cli.main import main
from symnav.app.runs.checkpoint import read_checkpoint
from symnav.app.runs.history import read_history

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
    assert "| map6 | ga | symmetric | 2 |" in table
    assert (out / "compare.csv").read_text().splitlines()[0] == (
        "track,optimizer,kind,seed,generations_to_success,generations_run,seconds,car_ticks"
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


def test_a_ga_run_is_reused_whatever_the_cma_es_step_size(tmp_path, capsys):
    """optimizer.sigma0 is CMA-ES's alone: a GA folder trained with another one is the same run."""
    out = tmp_path / "cmp"
    assert main(["compare", *COMMON, "--generations", "1", "--out", str(out)]) == 0
    stamp = (out / "symmetric-seed0" / "checkpoint.npz").stat().st_mtime_ns
    changed = [*COMMON, "--set", "optimizer.sigma0=0.3"]
    assert main(["compare", *changed, "--generations", "1", "--out", str(out)]) == 0
    assert (out / "symmetric-seed0" / "checkpoint.npz").stat().st_mtime_ns == stamp  # reused
    capsys.readouterr()
    cmaes = ["compare", *COMMON, "--optimizers", "cmaes", "--generations", "1", "--out", str(out)]
    assert main(cmaes) == 0
    assert main([*cmaes, "--set", "optimizer.sigma0=0.3"]) == 2  # CMA-ES's own: another run
    assert "holds a run of another configuration" in capsys.readouterr().err


def test_a_run_without_the_goal_bearing_is_reused_whatever_the_bearing_settings(tmp_path, capsys):
    """sensor.bearing and bearing_gain are read only with sensor.goal_bearing: a folder trained
    before their defaults changed (gradient, 1) is the same run; with the bearing, another."""
    out = tmp_path / "cmp"
    old = [*COMMON, "--set", "sensor.bearing=gradient", "--set", "sensor.bearing_gain=1"]
    assert main(["compare", *old, "--generations", "1", "--out", str(out)]) == 0
    stamp = (out / "symmetric-seed0" / "checkpoint.npz").stat().st_mtime_ns
    assert main(["compare", *COMMON, "--generations", "1", "--out", str(out)]) == 0
    assert (out / "symmetric-seed0" / "checkpoint.npz").stat().st_mtime_ns == stamp  # reused
    capsys.readouterr()
    seeing = ["--set", "sensor.goal_bearing=true"]
    bearing = tmp_path / "bearing"
    assert main(["compare", *old, *seeing, "--generations", "1", "--out", str(bearing)]) == 0
    assert main(["compare", *COMMON, *seeing, "--generations", "1", "--out", str(bearing)]) == 2
    assert "holds a run of another configuration" in capsys.readouterr().err


def test_every_seed_gets_the_generations_asked_for(tmp_path, capsys):
    """A finished seed's length never becomes the next seed's budget."""
    from symnav.app.setup.config import load_config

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
        track, optimizer, kind, seed, found, ran, seconds, car_ticks = row.split(",")
        assert track == "map1" and int(ran) == (int(found) if found else 5)
        if not found:
            assert ">5" in table


def test_optimizers_side_by_side_with_their_cost(tmp_path, capsys):
    out = tmp_path / "cmp"
    args = ["compare", *COMMON, "--optimizers", "ga,cmaes", "--generations", "2"]
    assert main([*args, "--out", str(out)]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0] == (
        "| track | optimizer | kind | seeds | generations to success (each seed) | median "
        "| median seconds | median car-ticks |"
    )
    assert [line.split(" | ")[0:3] for line in table[2:]] == [
        ["| map6", "ga", "symmetric"],
        ["| map6", "cmaes", "symmetric"],
    ]
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == [
        "cmaes-symmetric-seed0",
        "cmaes-symmetric-seed1",
        "symmetric-seed0",
        "symmetric-seed1",
    ]
    for line in (out / "compare.csv").read_text().splitlines()[1:]:
        track, optimizer, kind, seed, found, ran, seconds, car_ticks = line.split(",")
        folder = out / (f"{kind}-seed{seed}" if optimizer == "ga" else f"cmaes-{kind}-seed{seed}")
        rows = read_history(folder / "history.csv")
        spent = rows[: int(found) if found else len(rows)]
        assert int(car_ticks) == sum(r.car_ticks for r in spent) > 0
        assert float(seconds) == round(sum(r.seconds for r in spent), 3)
        config = (folder / "config.yaml").read_text()
        assert f"kind: {optimizer}" in config


def test_bad_optimizers_are_one_line_errors(tmp_path, capsys):
    for given, message in [
        ("ga,pso", "--optimizers takes a comma list of distinct optimizers from ga, cmaes"),
        ("ga,ga", "(got 'ga,ga')"),
        ("", "(got '')"),
    ]:
        assert main(["compare", "--optimizers", given, "--out", str(tmp_path / "x")]) == 2
        assert message in capsys.readouterr().err
    for item, message in [
        ("optimizer.kind=cmaes", "the optimizers are --optimizers, not --set optimizer.kind"),
        ("network.kind=symmetric", "the network kinds are --kinds, not --set network.kind"),
    ]:
        assert main(["compare", "--set", item, "--out", str(tmp_path / "x")]) == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
