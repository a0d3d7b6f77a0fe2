"""The documented upper bounds: each refuses a value past it with a ParamError (or a located
TrackFormatError) naming the field, and accepts the value at the bound."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest

from symnav.agents.episode import MAX_TICKS, EpisodeParams
from symnav.agents.ga import (
    MAX_GENE_BOUND,
    MAX_POPULATION,
    MAX_POPULATION_GENES,
    GAParams,
    GeneticAlgorithm,
)
from symnav.agents.network import MAX_GENES, MAX_LAYER, MAX_LAYERS, NetworkSpec
from symnav.physics.sensors import MAX_NOISE_STD, MAX_RANGE, MIN_RANGE, SensorSpec
from symnav.physics.vehicle import MAX_DT, MAX_SIZE, MAX_SUBSTEPS, VehicleParams
from symnav.tracks import progress
from symnav.tracks.model import Goal, ParamError, Start, Track
from symnav.tracks.progress import MAX_CELL, MAX_GRID_CELLS, MIN_CELL, ProgressField
from symnav.tracks.track_file import MAX_AREA, MAX_SIDE, TrackFormatError, loads


def refused(make, *args, **kwargs) -> ParamError:
    with pytest.raises(ParamError) as info:
        make(*args, **kwargs)
    return info.value


# --- VehicleParams -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["length", "width", "lf", "lr"])
def test_vehicle_size_bound(name):
    error = refused(VehicleParams, **{name: MAX_SIZE * 1.5})
    assert error.name == name
    assert str(error) == f"{name}: must be <= {MAX_SIZE:g} px (got {MAX_SIZE * 1.5!r})"


def test_vehicle_sizes_at_the_bound_are_accepted():
    car = VehicleParams(length=MAX_SIZE, width=MAX_SIZE, lf=MAX_SIZE / 2, lr=MAX_SIZE / 2)
    assert car.length == car.width == MAX_SIZE


def test_vehicle_dt_bound():
    assert VehicleParams(dt=MAX_DT, speed=1.0).dt == MAX_DT
    error = refused(VehicleParams, dt=MAX_DT + 1, speed=1.0)
    assert error.name == "dt"
    assert str(error) == f"dt: must be <= {MAX_DT:g} (got {MAX_DT + 1!r})"


@pytest.mark.parametrize("speed", [1e9, 1e20, 1e308])
def test_vehicle_speed_too_fast_for_the_collision_checks(speed):
    car = VehicleParams()
    most = MAX_SUBSTEPS * min(car.length, car.width) / 2
    error = refused(VehicleParams, speed=speed)
    assert (error.name, error.related) == ("speed", ("dt", "length", "width"))
    assert str(error) == (
        f"speed: speed * dt must be <= {most:g} px a tick ({MAX_SUBSTEPS} collision checks "
        f"of half the car's smaller side; got {speed * car.dt!r})"
    )


def test_vehicle_speed_at_the_bound_is_accepted():
    car = VehicleParams()
    most = MAX_SUBSTEPS * min(car.length, car.width) / 2
    assert VehicleParams(speed=most).speed == most
    assert VehicleParams(speed=most / 4, dt=4.0).dt == 4.0
    assert refused(VehicleParams, speed=most / 4, dt=4.5).name == "speed"  # the product counts
    # The smaller side sets it: a square car of the same length may go twice as fast.
    assert VehicleParams(width=car.length, speed=2 * most).speed == 2 * most


# --- SensorSpec ----------------------------------------------------------------------------------

SENSOR = dict(
    model="lidar", beams=25, fov_deg=145.0, max_range=240.0, noise="factor", noise_std=0.05
)


@pytest.mark.parametrize("max_range", [1e-9, 0.5, MAX_RANGE * 1.01, 1e308])
def test_sensor_range_bounds(max_range):
    error = refused(SensorSpec, **{**SENSOR, "max_range": max_range})
    assert error.name == "max_range"
    assert str(error) == (
        f"max_range: must be between {MIN_RANGE:g} and {MAX_RANGE:g} px (got {max_range!r})"
    )


def test_sensor_range_at_the_bounds_is_accepted():
    for max_range in (MIN_RANGE, MAX_RANGE):
        assert SensorSpec(**{**SENSOR, "max_range": max_range}).max_range == max_range


def test_sensor_noise_bound():
    error = refused(SensorSpec, **{**SENSOR, "noise_std": 11})
    assert error.name == "noise_std"
    assert str(error) == f"noise_std: must be between 0 and {MAX_NOISE_STD:g} (got 11)"
    assert SensorSpec(**{**SENSOR, "noise_std": MAX_NOISE_STD}).noise_std == MAX_NOISE_STD


# --- NetworkSpec ---------------------------------------------------------------------------------


def test_network_layer_size_bound():
    error = refused(NetworkSpec, (25, 2000, 2))
    assert error.name == "layers"
    assert str(error) == (
        f"layers: every layer size must be <= {MAX_LAYER} (got layers (25, 2000, 2))"
    )
    assert NetworkSpec((MAX_LAYER, 2)).layers == (MAX_LAYER, 2)


def test_network_layer_count_bound():
    error = refused(NetworkSpec, (4,) * (MAX_LAYERS + 1))
    assert error.name == "layers"
    assert str(error) == f"layers: must be <= {MAX_LAYERS} sizes (got {MAX_LAYERS + 1})"
    assert len(NetworkSpec((4,) * MAX_LAYERS).layers) == MAX_LAYERS


def test_network_gene_bound():
    side = math.isqrt(MAX_GENES)
    assert side * side == MAX_GENES
    spec = NetworkSpec((side, side), kind="unconstrained")
    assert spec.n_genes == MAX_GENES  # accepted at the bound
    error = refused(NetworkSpec, (side, side + 1), kind="unconstrained")
    assert error.name == "layers"
    assert str(error) == (
        f"layers: needs {side * (side + 1)} genes, more than {MAX_GENES} (got ({side}, {side + 1}))"
    )
    # Layers each within MAX_LAYER can still add up to too many genes.
    big = (MAX_LAYER,) * MAX_LAYERS
    error = refused(NetworkSpec, big, kind="unconstrained", bias=True)
    assert error.name == "layers" and "genes, more than" in error.message


# --- GAParams and GeneticAlgorithm ---------------------------------------------------------------


def test_ga_population_bound():
    error = refused(GAParams, population=10**6)
    assert error.name == "population"
    assert str(error) == f"population: must be <= {MAX_POPULATION} (got 1000000)"
    assert GAParams(population=MAX_POPULATION).population == MAX_POPULATION
    assert refused(GAParams, population=MAX_POPULATION + 1).name == "population"


def test_ga_population_given_as_a_float():
    error = refused(GAParams, population=1e6)
    assert str(error) == "population: must be an integer (got 1000000.0)"


@pytest.mark.parametrize(
    ("name", "number"),
    [("gene_low", -1e308), ("gene_low", -MAX_GENE_BOUND * 1.5), ("gene_high", 1e308)],
)
def test_ga_gene_bound(name, number):
    error = refused(GAParams, **{name: number})
    assert error.name == name
    assert str(error) == (
        f"{name}: must be between {-MAX_GENE_BOUND:g} and {MAX_GENE_BOUND:g} (got {number!r})"
    )


def test_ga_genes_at_the_bound_are_accepted():
    params = GAParams(gene_low=-MAX_GENE_BOUND, gene_high=MAX_GENE_BOUND)
    assert (params.gene_low, params.gene_high) == (-MAX_GENE_BOUND, MAX_GENE_BOUND)


def test_ga_population_times_genes_bound():
    params = GAParams(population=MAX_POPULATION)
    genes = MAX_POPULATION_GENES // MAX_POPULATION * 2
    error = refused(GeneticAlgorithm(params).check, genes)
    values = MAX_POPULATION * genes
    assert error.name == "population" and error.related == ("n_genes",)
    assert str(error) == (
        f"population: population x genes = {MAX_POPULATION} x {genes} = {values} genes "
        f"(~{values * 8 / 2**30:.1f} GiB a copy), more than {MAX_POPULATION_GENES}"
    )
    most = MAX_POPULATION_GENES // MAX_POPULATION
    assert GeneticAlgorithm(params).check(most) is None
    assert refused(GeneticAlgorithm(params).check, most + 1).name == "population"


def test_ga_population_times_genes_bound_with_a_numpy_integer():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy's overflow warning
        error = refused(
            GeneticAlgorithm(GAParams(population=MAX_POPULATION)).check, np.int64(2**62)
        )
    assert error.name == "population"


# --- EpisodeParams -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["max_ticks", "stall_ticks"])
def test_episode_tick_bounds(name):
    error = refused(EpisodeParams, **{name: 10**12})
    assert error.name == name
    assert str(error) == f"{name}: must be between 1 and {MAX_TICKS} (got {10**12})"
    assert getattr(EpisodeParams(**{name: MAX_TICKS}), name) == MAX_TICKS
    assert refused(EpisodeParams, **{name: MAX_TICKS + 1}).name == name


@pytest.mark.parametrize("cell", [1e-3, MIN_CELL / 2, MAX_CELL * 2, 2000, float("nan")])
def test_episode_progress_cell_bounds(cell):
    error = refused(EpisodeParams, progress_cell=cell)
    assert error.name == "progress_cell"
    assert str(error) == (
        f"progress_cell: must be between {MIN_CELL:g} and {MAX_CELL:g} px (got {cell!r})"
    )


def test_episode_progress_cell_at_the_bounds_is_accepted():
    for cell in (MIN_CELL, MAX_CELL):
        assert EpisodeParams(progress_cell=cell).progress_cell == cell


# --- ProgressField -------------------------------------------------------------------------------


def open_world(width: float, height: float) -> Track:
    return Track(
        name="big",
        size=(width, height),
        start=Start((20.0, 20.0), 45.0),
        goal=Goal((width - 30.0, height - 30.0), 20.0),
        walls=(),
    )


def test_progress_grid_bound():
    track = open_world(5000.0, 5000.0)
    error = refused(ProgressField.build, track, 0.5)
    cells = 10_000 * 10_000
    smallest = math.sqrt(5000.0 * 5000.0 / MAX_GRID_CELLS)
    assert error.name == "progress_cell"
    assert str(error) == (
        f"progress_cell: a 0.5 px grid over the 5000 x 5000 px world of 'big' has {cells} cells "
        f"(~{cells * 60 / 2**20:.0f} MB), more than {MAX_GRID_CELLS}; "
        f"use a cell of at least {smallest:.2f} px"
    )


def test_progress_grid_at_the_bound_is_built(monkeypatch):
    """A grid of exactly MAX_GRID_CELLS cells is built (with a small bound, to stay quick)."""
    monkeypatch.setattr(progress, "MAX_GRID_CELLS", 100 * 100)
    track = open_world(100.0, 100.0)
    field = ProgressField.build(track, 1.0)  # 100 x 100 cells
    assert field.total > 0
    error = refused(ProgressField.build, track, 0.99)  # 102 x 102 cells
    assert error.name == "progress_cell" and "has 10404 cells" in error.message


def test_the_advised_cell_is_accepted(monkeypatch):
    monkeypatch.setattr(progress, "MAX_GRID_CELLS", 10_000)  # the same arithmetic, quick
    track = open_world(300.0, 700.0)
    error = refused(ProgressField.build, track, 1.0)
    advised = float(re.search(r"use a cell of at least ([0-9.]+) px", error.message).group(1))
    assert ProgressField.build(track, advised).total > 0


# --- track files ---------------------------------------------------------------------------------

BASE = """\
format: 1
name: t
size: [400, 200]
start: {position: [60, 100], heading: 0}
goal: {position: [340, 100], radius: 30}
walls: []
"""


def with_size(size: str) -> str:
    return BASE.replace("size: [400, 200]", f"size: {size}")


def track_error(text: str, **options) -> TrackFormatError:
    with pytest.raises(TrackFormatError) as info:
        loads(text, "bad.yaml", **options)
    return info.value


@pytest.mark.parametrize(
    ("size", "index", "column", "side"),
    [
        ("[1e6, 1e6]", 0, 8, "1000000.0"),
        ("[1e7, 280]", 0, 8, "10000000.0"),  # past MAX_SIDE before its area is looked at
        ("[400, 1e6]", 1, 13, "1000000.0"),
        ("[50001, 200]", 0, 8, "50001"),
    ],
)
def test_track_side_bound(size, index, column, side):
    error = track_error(with_size(size))
    assert error.path == ("size", index)
    message = f"size[{index}]: must be <= {MAX_SIDE:g} px (got {side})"
    assert str(error) == f"bad.yaml:3:{column}: {message}"


@pytest.mark.parametrize(
    ("width", "height"), [(MAX_SIDE, MAX_AREA / MAX_SIDE + 1), (5001.0, 5000.0)]
)
def test_track_area_bound(width, height):
    error = track_error(with_size(f"[{width:g}, {height:g}]"))
    assert (error.path, error.line, error.column) == (("size",), 3, 7)
    assert str(error) == (
        f"bad.yaml:3:7: size: the world may cover at most {MAX_AREA:g} px^2, e.g. 5000 x 5000 "
        f"(got {width:g} x {height:g})"
    )


@pytest.mark.parametrize(
    ("width", "height"), [(MAX_SIDE, MAX_AREA / MAX_SIDE), (5000.0, 5000.0), (400.0, MAX_SIDE)]
)
def test_track_sizes_at_the_bounds_are_accepted(width, height):
    track = loads(with_size(f"[{width:g}, {height:g}]"), "ok.yaml", playable=False)
    assert track.size == (width, height)


def test_track_lane_width_bound():
    error = track_error(BASE + "lane_width: 401\n")
    assert (error.path, error.line) == (("lane_width",), 7)
    assert str(error) == (
        "bad.yaml:7:13: lane_width: must be <= the world's larger side 400 px (got 401)"
    )
    assert loads(BASE + "lane_width: 400\n", "ok.yaml").lane_width == 400.0


@pytest.mark.parametrize("goal_x", ["80", "90"])  # 90: the start on the circle is inside
def test_a_start_inside_the_goal_circle_is_refused(goal_x):
    text = BASE.replace("position: [340, 100]", f"position: [{goal_x}, 100]")
    error = track_error(text)
    assert (error.path, error.line) == (("goal",), 5)
    assert str(error) == (
        "bad.yaml:5:7: goal: the start lies inside the goal circle, so every episode would end "
        f"before it began (got start at [60.0, 100.0], goal at [{goal_x}.0, 100.0] radius 30)"
    )


def test_a_start_just_outside_the_goal_circle_is_accepted():
    track = loads(BASE.replace("position: [340, 100]", "position: [90.01, 100]"), "ok.yaml")
    assert track.goal.position == (90.01, 100.0)
