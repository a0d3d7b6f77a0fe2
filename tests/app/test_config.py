"""The run configuration: defaults, overrides, located errors, round trip."""

from __future__ import annotations

import dataclasses

import pytest

from symnav.agents.episode import EpisodeParams
from symnav.agents.ga import GAParams
from symnav.agents.network import DEFAULT_HIDDEN, NetworkSpec
from symnav.app.setup.config import (
    ConfigError,
    dumps_config,
    episode_params,
    ga_params,
    load_config,
    network_spec,
    sensor_spec,
    vehicle_params,
)
from symnav.app.setup.sections import SECTIONS, Config
from symnav.physics.sensors import DEFAULT_BEAMS, DEFAULT_MODEL, SensorSpec
from symnav.physics.vehicle import VehicleParams


def test_defaults_are_the_papers():
    c = load_config()
    assert (c.ga.population, c.ga.crossover_probability, c.ga.mutation_probability) == (
        200,
        1.0,
        0.1,
    )
    assert (c.ga.selection, c.ga.tournament_size) == ("tournament", 10)
    assert (c.ga.crossover_cut_mean, c.ga.crossover_cut_std) == (0.95, 0.05)
    assert (c.sensor.model, c.sensor.beams) == ("basic", 25)
    assert (c.network.kind, c.network.hidden, c.network.bias) == ("symmetric", (8,), False)
    assert c.track.name == "map6"


def test_sections_mirror_the_domain_parameters():
    """Config sections and the domain dataclasses they build share names and defaults."""
    c = Config()
    assert dataclasses.asdict(c.ga) == dataclasses.asdict(GAParams())
    assert dataclasses.asdict(c.vehicle) == dataclasses.asdict(VehicleParams())
    episode = EpisodeParams()
    assert (c.episode.max_ticks, c.episode.stall_ticks, c.episode.progress) == (
        episode.max_ticks,
        episode.stall_ticks,
        episode.progress,
    )
    assert c.track.progress_cell == episode.progress_cell
    assert (c.sensor.model, c.sensor.beams) == (DEFAULT_MODEL, DEFAULT_BEAMS)
    assert (c.network.kind, c.network.bias) == (NetworkSpec.kind, NetworkSpec.bias)
    assert c.network.hidden == DEFAULT_HIDDEN


# Config keeps bounds only where no domain object has a rule for the field (or a stricter one).
OWN_BOUNDS = {
    "vehicle.speed",
    "track.resample_every",
    "run.seed",
    "run.generations",
    "run.workers",
    "run.record_every",
    "run.car_tick_budget",
}


def test_rules_are_not_repeated_in_the_config():
    bounded = {
        f"{name}.{f.name}"
        for name in SECTIONS
        for f in dataclasses.fields(SECTIONS[name])
        if {"min", "max", "above"} & set(f.metadata)
    }
    assert bounded == OWN_BOUNDS


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("vehicle.lf=30", "vehicle.lf: lf + lr must not exceed the car length 40.0 (got 44.0)"),
        ("vehicle.max_steer_deg=90", "vehicle.max_steer_deg: must be < 90 (got 90.0)"),
        ("vehicle.width=0", "vehicle.width: must be > 0 (got 0.0)"),
        ("sensor.beams=1001", "sensor.beams: must be <= 1000 (got 1001)"),
        ("sensor.fov_deg=400", "sensor.fov_deg: must be in (0, 360] (got 400.0)"),
        ("sensor.max_range=0", "sensor.max_range: must be between 1 and 1e+06 px (got 0.0)"),
        ("ga.crossover_cut_std=-1", "ga.crossover_cut_std: must be >= 0 (got -1.0)"),
        ("ga.tournament_size=0", "ga.tournament_size: must be >= 1 (got 0)"),
        ("episode.max_ticks=0", "episode.max_ticks: must be between 1 and 1000000 (got 0)"),
        ("track.progress_cell=0", "track.progress_cell: must be between 0.5 and 100 px (got 0.0)"),
    ],
)
def test_domain_rules_reach_the_config_with_the_field(override, message):
    with pytest.raises(ConfigError) as err:
        load_config(None, [override])
    assert str(err.value) == f"--set {override}: {message}"


def test_a_later_override_may_repair_an_earlier_one():
    assert load_config(None, ["ga.population=1", "ga.population=3", "ga.tournament_size=3"])


def test_noisy_models_take_noise_std():
    c = load_config(None, ["sensor.model=lidar", "sensor.noise_std=0.2"])
    assert c.sensor.noise_std == 0.2


def test_cross_field_rule_points_at_the_field_the_user_wrote(tmp_path):
    """vehicle.lf is named; lr, which the file holds, is where it points."""
    path = tmp_path / "c.yaml"
    path.write_text("vehicle:\n  lr: 30\n")
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert str(err.value) == (
        f"{path}:2:7: vehicle.lf: lf + lr must not exceed the car length 40.0 (got 44.0)"
    )


def test_network_layer_rule_points_at_hidden(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("network:\n  kind: unconstrained\n  hidden: [4, 0]\n")
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert str(err.value).startswith(f"{path}:3:11: network.hidden: every layer size must be")


def test_bias_rule_points_at_the_override_that_set_it(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("network:\n  kind: symmetric\n")
    with pytest.raises(ConfigError) as err:
        load_config(path, ["network.bias=true"])
    assert str(err.value).startswith("--set network.bias=true: network.bias: a symmetric network")


def test_overrides_apply_in_order():
    c = load_config(
        None,
        [
            "ga.population=50",
            "sensor.beams=15",
            "network.hidden=[8, 4]",
            "ga.population=60",
            "sensor.fov_deg=120",
        ],
    )
    assert c.ga.population == 60
    assert c.sensor.beams == 15
    assert c.network.hidden == (8, 4)
    assert c.sensor.fov_deg == 120.0


def test_dump_then_load_is_identity(tmp_path):
    c = load_config(None, ["ga.selection=elitism", "sensor.model=lidar", "run.seed=7"])
    path = tmp_path / "c.yaml"
    path.write_text(dumps_config(c))
    assert load_config(path) == c


def test_every_number_has_a_unit_in_the_dump():
    numeric = {
        f"{name}.{f.name}": f.metadata["unit"]
        for name in SECTIONS
        for f in dataclasses.fields(SECTIONS[name])
        if f.metadata["kind"] in ("int", "float", "int_list")
    }
    assert {k for k, unit in numeric.items() if not unit} == {"run.seed"}
    dump = dumps_config(Config())
    for key, unit in numeric.items():
        if unit:
            assert f"  {key.split('.')[1]}: " in dump and f"# [{unit}]" in dump


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("ga.population=1", "--set ga.population=1: ga.population: must be >= 2 (got 1)"),
        ("ga.mutation_probability=1.5", "ga.mutation_probability: must be <= 1 (got 1.5)"),
        ("ga.crossover_probability=-0.1", "ga.crossover_probability: must be >= 0 (got -0.1)"),
        ("sensor.beams=0", "sensor.beams: must be >= 1 (got 0)"),
        ("sensor.beams=2.5", "sensor.beams: expected a whole number (got 2.5)"),
        ("sensor.model=sonar", "sensor.model: must be one of basic, camera, lidar"),
        ("ga.selection=best", "ga.selection: must be one of tournament, top_random"),
        ("ga.colour=1", "ga.colour: unknown key (allowed: population"),
        ("gaa.population=1", "gaa: unknown section (allowed: track, vehicle"),
        ("vehicle.speed=.nan", "vehicle.speed: expected a finite number (got nan)"),
        ("vehicle.speed=0", "vehicle.speed: must be > 0 (got 0)"),
        (
            "network.hidden=[8, 0]",
            "network.hidden: every layer size must be >= 1 (got layers (25, 8, 0, 2))",
        ),
        ("network.bias=true", "network.bias: a symmetric network has no biases"),
        ("run.stop_on_success=maybe", "run.stop_on_success: expected true or false"),
        ("population=3", "--set population=3: expected SECTION.KEY=VALUE"),
        ("ga.gene_high=-2", "ga.gene_high: must be > gene_low = -1.0 (got -2.0)"),
        ("sensor.noise_std=0.1", "sensor.noise_std: the basic sensor is noise-free"),
    ],
)
def test_bad_override_names_the_field(override, message):
    with pytest.raises(ConfigError) as err:
        load_config(None, [override])
    assert message in str(err.value)
    assert str(err.value).startswith(f"--set {override}: ")


def test_file_errors_name_file_line_and_column(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("ga:\n  population: 50\n  selection: best\nsensor:\n  beams: 0\n")
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert str(err.value).startswith(f"{path}:3:14: ga.selection: must be one of")


def test_file_unknown_key_and_section(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("ga:\n  population: 50\n  popsize: 3\n")
    with pytest.raises(ConfigError, match=r":3:3: ga.popsize: unknown key"):
        load_config(path)
    path.write_text("# comment\ngenetic:\n  population: 50\n")
    with pytest.raises(ConfigError, match=r":2:1: genetic: unknown section"):
        load_config(path)


def test_file_syntax_error_is_located(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("ga:\n  population: [1, 2\n")
    with pytest.raises(ConfigError, match=r"bad.yaml:\d+:\d+: YAML syntax error"):
        load_config(path)


def test_cross_check_located_in_file(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("ga:\n  population: 5\n  selection: elitism\n  elite_count: 6\n")
    with pytest.raises(
        ConfigError, match=r"c.yaml:4:16: ga.elite_count: must be <= population = 5 \(got 6\)"
    ):
        load_config(path)


def test_missing_file():
    with pytest.raises(ConfigError, match="cannot read"):
        load_config("/nonexistent/config.yaml")


def test_cross_check_points_at_the_field_the_file_holds(tmp_path):
    """ga.tournament_size is not in the file; the error points at ga.population, which is."""
    path = tmp_path / "c.yaml"
    path.write_text("# small run\nga:\n  population: 5\n")
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert str(err.value).startswith(f"{path}:3:15: ga.tournament_size: must be <= population = 5")


def test_builders_give_the_domain_objects():
    c = load_config(None, ["sensor.model=lidar", "network.hidden=[6, 4]", "track.progress_cell=4"])
    assert vehicle_params(c) == VehicleParams()
    assert ga_params(c) == GAParams()
    assert episode_params(c) == EpisodeParams(progress_cell=4.0)
    assert network_spec(c) == NetworkSpec((25, 6, 4, 2))
    assert sensor_spec(c, 60.0) == SensorSpec.from_model("lidar", 60.0)


def test_an_override_that_is_not_text_is_a_type_error():
    with pytest.raises(
        TypeError, match=r"^overrides must be 'section.key=value' strings \(got 5\)"
    ):
        load_config(None, [5])
