"""Front rangefinders: the five sensor models of docs/method.md, pymunk segment queries, noise.

Beams start at the car's front centre, spread evenly over the field of view centred on
the heading (both edges included), and read the distance [px] to the first wall along
the beam, or `max_range` when nothing is hit. Cars never see each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pymunk
from pymunk._chipmunk_cffi import ffi, lib

from symnav.physics.world import WALLS_ONLY, World, wall_space
from symnav.tracks.model import ParamError

if TYPE_CHECKING:
    from symnav.physics.raycast import BatchedRaycaster

# model: (field of view [deg], max range [lane widths], noise form, noise mean, noise std)
MODELS: dict[str, tuple[float, float, str, float, float]] = {
    "basic": (180.0, 3.0, "none", 0.0, 0.0),
    "camera": (100.0, 1.5, "none", 0.0, 0.0),
    "lidar": (145.0, 3.0, "factor", 1.0, 0.05),
    "radar_long": (110.0, 5.0, "factor", 1.0, 0.10),
    "radar_medium": (160.0, 2.5, "additive", 0.0, 0.15),
}
NOISE_FORMS = ("factor", "additive")
"""How a noisy beam's reading r is drawn: `factor`, r * N(mean, std); `additive`,
r + std * max_range * N(mean, 1). (docs/method.md: the medium radar's N(0, 0.15) read both
ways is the reading radar_zero_mean.)"""
NOISE_KINDS = ("none", *NOISE_FORMS)
LEGACY_NOISE_KINDS = {"multiplicative": "factor"}
"""A noise kind's earlier name, as best.yaml files of older versions write it."""
MAX_NOISE_MEAN = 10.0  # [1] bound of |noise_mean| (a factor, or a multiple of std * max_range)
BACKENDS = ("pymunk", "batched")
DEFAULT_MODEL = "basic"  # the paper's sensor
DEFAULT_BEAMS = 25
MAX_BEAMS = 1000  # a sanity bound: beams cost memory and time per car and tick
MIN_RANGE, MAX_RANGE = 1.0, 1e6  # [px] bounds of max_range: a beam of a pixel to a big world
MAX_NOISE_STD = 10.0  # [1] bound of noise_std (already 10x a reading's own size)
BEARINGS = ("gradient", "route")
"""What the goal bearing input reads: `gradient`, the geodesic distance's local gradient
(ProgressField.goal_bearing); `route`, the angle to the route's look-ahead target
(tracks.route.RouteField.bearing)."""
MAX_BEARING_GAIN = 20.0  # [1] bound of bearing_gain
DEFAULT_BEARING = "route"
DEFAULT_BEARING_GAIN = 16.0  # [1] chosen by measurement (docs/method.md, "The goal bearing")
BEARING_BEFORE = {"bearing": "gradient", "bearing_gain": 1.0}
"""What the goal bearing was before the fields `bearing` and `bearing_gain` existed: files
(best.yaml, a run's config.yaml) written without them trained with these."""


@dataclass(frozen=True)
class SensorSpec:
    """One rangefinder's configuration.

    Attributes:
        model: one of MODELS.
        beams: number of beams, 1 to MAX_BEAMS.
        fov_deg: field of view [deg], centred on the heading.
        max_range: maximum range [px]; readings lie in [0, max_range].
        noise: 'none'; 'factor', r * N(noise_mean, noise_std); or 'additive',
            r + noise_std * max_range * N(noise_mean, 1).
        bearing: with goal_bearing, how the bearing is computed (BEARINGS); unused without.
        bearing_gain: with goal_bearing, the factor [1] on bearing / pi, in (0, 20].
        noise_std: standard deviation of the noise: of the factor, or in units of max_range
            when additive.
        noise_mean: mean of the factor (1 for the lidar and the long radar), or of the
            additive variate in units of noise_std * max_range (0 for the medium radar);
            None: that identity mean of the form.

    Invalid values raise ParamError (a ValueError) naming the field.
    """

    model: str
    beams: int
    fov_deg: float
    max_range: float
    noise: str
    noise_std: float
    goal_bearing: bool = False  # one more input: the bearing to the goal along the geodesic path
    noise_mean: float | None = None  # [1] see `noise`; None: 1 for a factor, 0 otherwise
    bearing: str = DEFAULT_BEARING  # one of BEARINGS: how the goal bearing is computed
    bearing_gain: float = DEFAULT_BEARING_GAIN  # [1] the network sees gain x bearing / pi (odd)

    def __post_init__(self) -> None:
        _one_of("model", self.model, tuple(MODELS))
        if not isinstance(self.goal_bearing, (bool, np.bool_)):
            raise ParamError("goal_bearing", f"must be true or false (got {self.goal_bearing!r})")
        object.__setattr__(self, "goal_bearing", bool(self.goal_bearing))
        _one_of("bearing", self.bearing, BEARINGS)
        gain = self.bearing_gain
        if isinstance(gain, bool) or not isinstance(gain, (int, float, np.number)):
            raise ParamError("bearing_gain", f"must be a number (got {gain!r})")
        if not (math.isfinite(gain) and 0 < gain <= MAX_BEARING_GAIN):
            raise ParamError("bearing_gain", f"must be in (0, {MAX_BEARING_GAIN:g}] (got {gain!r})")
        object.__setattr__(self, "bearing_gain", float(gain))
        beams = self.beams
        if isinstance(beams, bool) or not isinstance(beams, (int, np.integer)):
            raise ParamError("beams", f"must be an integer (got {beams!r})")
        if beams < 1:
            raise ParamError("beams", f"must be >= 1 (got {beams!r})")
        if beams > MAX_BEAMS:
            raise ParamError("beams", f"must be <= {MAX_BEAMS} (got {beams!r})")
        object.__setattr__(self, "noise", LEGACY_NOISE_KINDS.get(self.noise, self.noise))
        if self.noise_mean is None:  # the identity: no bias, as every model's default
            object.__setattr__(self, "noise_mean", 1.0 if self.noise == "factor" else 0.0)
        if isinstance(self.noise_mean, bool) or not isinstance(self.noise_mean, (int, float)):
            raise ParamError("noise_mean", f"must be a number (got {self.noise_mean!r})")
        for name in ("fov_deg", "max_range", "noise_std", "noise_mean"):
            if not math.isfinite(getattr(self, name)):
                raise ParamError(name, f"must be a finite number (got {getattr(self, name)!r})")
        if not 0 < self.fov_deg <= 360:
            raise ParamError("fov_deg", f"must be in (0, 360] (got {self.fov_deg!r})")
        if not MIN_RANGE <= self.max_range <= MAX_RANGE:
            raise ParamError(
                "max_range",
                f"must be between {MIN_RANGE:g} and {MAX_RANGE:g} px (got {self.max_range!r})",
            )
        _one_of("noise", self.noise, NOISE_KINDS)
        if not 0 <= self.noise_std <= MAX_NOISE_STD:
            raise ParamError(
                "noise_std", f"must be between 0 and {MAX_NOISE_STD:g} (got {self.noise_std!r})"
            )
        if not -MAX_NOISE_MEAN <= self.noise_mean <= MAX_NOISE_MEAN:
            raise ParamError(
                "noise_mean",
                f"must be between {-MAX_NOISE_MEAN:g} and {MAX_NOISE_MEAN:g} "
                f"(got {self.noise_mean!r})",
            )

    @classmethod
    def from_model(
        cls,
        model: str,
        lane_width: float,
        beams: int = DEFAULT_BEAMS,
        fov_deg: float | None = None,
        max_range: float | None = None,
        noise_std: float | None = None,
        goal_bearing: bool = False,
        noise_form: str | None = None,
        noise_mean: float | None = None,
        bearing: str = DEFAULT_BEARING,
        bearing_gain: float = DEFAULT_BEARING_GAIN,
    ) -> SensorSpec:
        """The docs/method.md defaults of `model` on a track of `lane_width` [px], with overrides.

        A noise-free model takes no noise override (ParamError naming the first given).
        """
        _one_of("model", model, tuple(MODELS))
        fov, lanes, noise, mean, std = MODELS[model]
        given = {"noise_std": noise_std, "noise_form": noise_form, "noise_mean": noise_mean}
        for name, value in given.items():
            if value is not None and noise == "none":
                noisy = ", ".join(m for m, row in MODELS.items() if row[2] != "none")
                raise ParamError(
                    name,
                    f"the {model} sensor is noise-free; noisy models: {noisy} (got {value!r})",
                    related=("model",),
                )
        if noise_form is not None:
            _one_of("noise_form", noise_form, NOISE_FORMS)
        return cls(
            model=model,
            beams=beams,
            fov_deg=fov if fov_deg is None else float(fov_deg),
            max_range=lanes * lane_width if max_range is None else float(max_range),
            noise=noise if noise_form is None else noise_form,
            noise_std=std if noise_std is None else float(noise_std),
            goal_bearing=goal_bearing,
            noise_mean=mean if noise_mean is None else float(noise_mean),
            bearing=bearing,
            bearing_gain=bearing_gain,
        )

    @property
    def inputs(self) -> int:
        """The network inputs this sensor gives: one a beam, and the bearing when on."""
        return self.beams + int(self.goal_bearing)

    @property
    def noise_free(self) -> bool:
        """True when readings are exact (no generator is ever drawn from): no noise, or a zero
        std around the identity (a factor of mean 1, an additive term of mean 0)."""
        identity = 1.0 if self.noise == "factor" else 0.0
        return self.noise == "none" or (self.noise_std == 0 and self.noise_mean == identity)

    def offsets(self) -> np.ndarray:
        """(beams,) beam angles [rad] relative to the heading, from -fov/2 to +fov/2.

        Exactly antisymmetric (offsets[k] == -offsets[-1 - k]); one beam looks straight ahead.
        """
        if self.beams == 1:
            return np.zeros(1)
        k = np.arange(self.beams, dtype=float)
        half = math.radians(self.fov_deg) / 2.0
        return half * ((2.0 * k - (self.beams - 1)) / (self.beams - 1))


def _one_of(name: str, value: object, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ParamError(name, f"must be one of {', '.join(choices)} (got {value!r})")


def beam_angles(headings: np.ndarray, spec: SensorSpec) -> np.ndarray:
    """(N, beams) absolute beam angles [rad] for cars with `headings` (N,) [rad]."""
    return np.asarray(headings, dtype=float).reshape(-1, 1) + spec.offsets()[None, :]


def beam_ends(origins: np.ndarray, headings: np.ndarray, spec: SensorSpec) -> np.ndarray:
    """(N, beams, 2) far ends [px] of every beam: origin + max_range * direction."""
    origins = np.asarray(origins, dtype=float).reshape(-1, 2)
    angles = beam_angles(headings, spec)
    ends = np.empty((*angles.shape, 2))
    ends[..., 0] = origins[:, 0:1] + spec.max_range * np.cos(angles)
    ends[..., 1] = origins[:, 1:2] + spec.max_range * np.sin(angles)
    return ends


def naive_measure(
    space: pymunk.Space, origins: np.ndarray, headings: np.ndarray, spec: SensorSpec
) -> np.ndarray:
    """(N, beams) ranges [px], one `Space.segment_query_first` per beam: the baseline."""
    origins = np.asarray(origins, dtype=float).reshape(-1, 2)
    ends = beam_ends(origins, headings, spec)
    out = np.empty(ends.shape[:2])
    for i in range(ends.shape[0]):
        start = (float(origins[i, 0]), float(origins[i, 1]))
        for j in range(ends.shape[1]):
            end = (float(ends[i, j, 0]), float(ends[i, j, 1]))
            info = space.segment_query_first(start, end, 0.0, WALLS_ONLY)
            out[i, j] = spec.max_range if info is None else info.alpha * spec.max_range
    return out


# cpSegmentQueryInfo read as doubles: the row length and the column of alpha.
assert ffi.sizeof("cpFloat") == 8 and ffi.sizeof("cpSegmentQueryInfo") % 8 == 0
_INFO_DOUBLES = ffi.sizeof("cpSegmentQueryInfo") // 8
_ALPHA = ffi.offsetof("cpSegmentQueryInfo", "alpha") // 8


class PymunkRangefinder:
    """Every beam of every car answered by Chipmunk's segment query, with little Python around it.

    Given a World, the queries run in a space of its walls alone (built once), so the cars'
    boxes, which all overlap at the start of an episode, cost the queries nothing; given a
    Space, they run in it. Either way the query filter sees walls only. Readings equal
    `naive_measure` exactly.

    The queries are called from a compiled loop (physics/chipmunk_query.py) where the platform's
    calling convention allows it, else from a cffi loop; `compiled` chooses (None: the compiled
    loop where available). Both call the same C function with the same arguments.
    """

    def __init__(
        self, space_or_world: pymunk.Space | World, spec: SensorSpec, compiled: bool | None = None
    ):
        if isinstance(space_or_world, World):
            space_or_world, _ = wall_space(space_or_world.segments)
        self.space = space_or_world
        self.spec = spec
        self._compiled = None
        if compiled is not False:
            from symnav.physics import chipmunk_query  # numba: imported only when a car senses

            if compiled or chipmunk_query.available():
                self._compiled = chipmunk_query.CompiledQuery(self.space, WALLS_ONLY)
        self._filter = ffi.new("cpShapeFilter *", WALLS_ONLY)[0]
        self._infos = ffi.new("cpSegmentQueryInfo[]", 0)
        self._slots: list = []  # pointers to each element of _infos, made once

    def measure(self, origins: np.ndarray, headings: np.ndarray) -> np.ndarray:
        """(N, beams) ranges [px] from `origins` (N, 2) [px] for `headings` (N,) [rad]."""
        origins = np.ascontiguousarray(origins, dtype=float).reshape(-1, 2)
        ends = beam_ends(origins, headings, self.spec)
        if self._compiled is not None:
            return self._compiled.measure(origins, ends, self.spec.max_range)
        n_cars, n_beams = ends.shape[:2]
        rays = n_cars * n_beams
        if len(self._infos) < rays:
            self._infos = ffi.new("cpSegmentQueryInfo[]", rays)
            self._slots = [self._infos + k for k in range(rays)]
        starts = ffi.from_buffer("cpVect[]", origins)
        finish = ffi.from_buffer("cpVect[]", ends)
        query, space, shape_filter = lib.cpSpaceSegmentQueryFirst, self.space._space, self._filter
        slots = self._slots
        for i in range(n_cars):
            start, k = starts[i], i * n_beams
            for end, slot in zip(finish[k : k + n_beams], slots[k : k + n_beams]):
                query(space, start, end, 0.0, shape_filter, slot)
        table = np.frombuffer(ffi.buffer(self._infos, rays * _INFO_DOUBLES * 8), dtype=float)
        return table[_ALPHA::_INFO_DOUBLES].reshape(n_cars, n_beams) * self.spec.max_range


def make_rangefinder(
    space_or_world: pymunk.Space | World, spec: SensorSpec, backend: str = "pymunk"
) -> PymunkRangefinder | BatchedRaycaster:
    """The rangefinder of `backend` (one of BACKENDS) over a world's walls: the lean pymunk
    segment query, or the compiled batched kernel of physics/raycast.py (same readings)."""
    if backend == "pymunk":
        return PymunkRangefinder(space_or_world, spec)
    if backend == "batched":
        from symnav.physics.raycast import BatchedRaycaster  # numba: imported only when asked for

        if not isinstance(space_or_world, World):
            raise TypeError("the batched backend reads its segments from a World")
        return BatchedRaycaster.from_world(space_or_world, spec)
    raise ValueError(f"unknown sensor backend {backend!r}; valid backends: {', '.join(BACKENDS)}")


class BeamNoise:
    """Per-car sensor noise: car i's draws come from `rngs[i]` alone, in a fixed order.

    The j-th normal variate car i ever uses is the j-th of its generator's stream, whatever
    other cars share a call, so results do not depend on how a population is split.
    Variates are drawn `block` ticks at a time, so a generator may be read ahead: give
    BeamNoise generators of its own.
    """

    def __init__(self, spec: SensorSpec, rngs: list[np.random.Generator], block: int = 64):
        if block < 1:
            raise ValueError(f"block must be >= 1 (got {block})")
        self.spec = spec
        self._rngs = list(rngs)
        self._size = block * spec.beams
        self._pool = np.empty((len(self._rngs), self._size))
        self._used = np.full(len(self._rngs), self._size, dtype=np.intp)  # all used: refill

    def apply(self, ranges: np.ndarray, cars: np.ndarray) -> np.ndarray:
        """Noisy copy of `ranges` (k, beams) [px] for `cars` (k,), clipped to [0, max_range]."""
        spec = self.spec
        ranges = np.asarray(ranges, dtype=float)
        cars = np.asarray(cars, dtype=np.intp).reshape(-1)
        if ranges.shape != (cars.size, spec.beams):
            raise ValueError(
                f"ranges must have shape ({cars.size}, {spec.beams}) (got {ranges.shape})"
            )
        if spec.noise_free:
            return np.clip(ranges, 0.0, spec.max_range)
        z = self._draw(cars)
        if spec.noise == "factor":  # r * N(mean, std)
            noisy = ranges * (spec.noise_mean + spec.noise_std * z)
        else:  # r + std * max_range * N(mean, 1); a zero mean adds nothing (not even a -0.0)
            shifted = z + spec.noise_mean if spec.noise_mean else z
            noisy = ranges + (spec.noise_std * spec.max_range) * shifted
        return np.clip(noisy, 0.0, spec.max_range, out=noisy)

    def replace(self, cars: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Car `cars[j]` draws from `rngs[j]` from now on (a car starting a new episode), as
        if it were a new BeamNoise's: nothing read ahead from its old generator is used."""
        cars = np.asarray(cars, dtype=np.intp).reshape(-1)
        if len(rngs) != cars.size:
            raise ValueError(f"{cars.size} cars need as many generators (got {len(rngs)})")
        for car, rng in zip(cars.tolist(), rngs):
            self._rngs[car] = rng
        self._used[cars] = self._size  # all used: the next draw refills from the new generator

    def refill(self, cars: np.ndarray) -> None:
        """Draw a new block for each of `cars` (distinct) whose pool has fewer than `beams`
        variates left, from its own generator (what the next `_draw` of them would do)."""
        for i in cars[self._used[cars] + self.spec.beams > self._size]:
            self._pool[i] = self._rngs[i].standard_normal(self._size)
            self._used[i] = 0

    @property
    def pool(self) -> tuple[np.ndarray, np.ndarray, int]:
        """(pool (cars, size), used (cars,), size): the variates drawn ahead and how many of
        each car's are used, for a compiled loop that reads them as `_draw` would (in place)."""
        return self._pool, self._used, self._size

    def _draw(self, cars: np.ndarray) -> np.ndarray:
        """(k, beams) standard normal variates, the next `beams` of each car's stream."""
        beams = self.spec.beams
        if np.count_nonzero(np.bincount(cars, minlength=1) > 1):
            raise ValueError("a car is listed twice")
        self.refill(cars)
        z = self._pool[cars[:, None], self._used[cars][:, None] + np.arange(beams)]
        self._used[cars] += beams
        return z
