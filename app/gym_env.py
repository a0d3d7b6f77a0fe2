"""`symnav/Track-v0`: one car on one track as a Gymnasium environment.

Importing this module registers the id; `gymnasium.make("symnav.app.gym_env:symnav/Track-v0")`
imports it by itself. The world, sensor, vehicle and episode rules are training's: each step is
one `Simulation.tick` (agents/episode.py), with the steering given instead of a network's.

- Observation: what the network sees, `Simulation.network_inputs`: each beam's range over the
  sensor's range, in [0, 1] (and, with `sensor.goal_bearing`, `sensor.bearing_gain` times the
  goal bearing over pi, in [-gain, gain]), float32. Noise comes from the environment's own
  generator, seeded by `reset(seed=...)`.
- Action: `Box(-1, 1, (1,))`, the steering angle as a fraction of the vehicle's maximum. The
  paper's network has two outputs o1, o2 in [-0.5, 0.5] and steers max_steer * (o1 - o2)
  clipped: the action is that (o1 - o2), clipped to [-1, 1].
- Reward: the geodesic progress gained this tick (the episode's best progress, as training
  counts it) over the track's total, so a whole successful episode sums to 1; minus
  COLLISION_PENALTY on the tick of a collision.
- `terminated` on a collision or the goal; `truncated` on the tick cap or the stall window
  (training's rules); `info`: `progress_fraction`, `success`, `collided`, `ticks`.
- `render_mode="rgb_array"` returns the renderer's frame (H, W, 3) uint8; `"human"` shows it in a
  window. pygame is imported only when a frame is asked for.

`TrackVectorEnv` (`gymnasium.make_vec(ENV_ID, num_envs=N, vectorization_mode=
"vector_entry_point")`) steps N such cars in one world. examples/ppo_first_goal.py trains
Stable-Baselines3's PPO on it (docs/results.md compares it with the GA).

Track sets: `TrackEnv(tracks=SET)` takes a set as `symnav train --tracks` does
(app/setup/track_sets.py: `generated:N[:SEED][,OPTION...]`, a folder of track files, a list file or
one track). Each `reset` draws one of its tracks, uniformly, from the environment's own
generator (the one `reset(seed=...)` seeds; the track first, then the noise), so a seed gives
one sequence of tracks; `reset(options={"track": NAME_OR_INDEX})` picks one instead, drawing
nothing for it. `info["track"]` names the episode's track. A track is loaded only when first
drawn, and its built simulation is kept for the next time it is drawn (at most `cache_size`
kept, the least recently used dropped first). `generated:N` without SEED trains on the seeds
`symnav train --tracks generated:N` draws from the config's `run.seed` (below 2**32, apart
from held-out sets); `held_out=True` takes `symnav evaluate --tracks`'s instead (from 2**32).
The spaces depend only on the sensor's beams: each track's sensor range is the model's
multiple of its own lane width (or `sensor.max_range`), so readings over it stay in [0, 1]
on every track. `reset(options={"noise": SeedSequence})` gives one episode's sensor noise
(what `api.evaluate_policy` drives `symnav evaluate`'s draws with), drawing nothing.
`observation_dtype=np.float64` gives the network's inputs unrounded, as a GA network sees them.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from symnav.agents.episode import Episode, Setup, Simulation
from symnav.agents.ga import MAX_POPULATION
from symnav.app.gym_track_set import TrackSet, set_loaders
from symnav.app.setup.build import build_setup, load_track
from symnav.app.setup.config import load_config
from symnav.app.setup.sections import Config
from symnav.app.training.train import vehicle_params
from symnav.tracks.builtin import DEFAULT_TRACK

ENV_ID = "symnav/Track-v0"
COLLISION_PENALTY = 1.0
"""Subtracted from the reward of the tick that ends an episode in a wall: as large as a whole
successful episode's reward, so that a crash never pays."""
DEFAULT_CACHE = 32
"""Built simulations a track set's environment keeps for tracks drawn again: a generated
track's takes about 0.25 s to build and 1.5 MB to keep."""
OBSERVATION_DTYPES = ("float32", "float64")


def _config(config: Config | str | os.PathLike | None, overrides) -> Config:
    if isinstance(config, Config):
        if overrides:
            raise ValueError("give overrides with a config file or none, not with a Config")
        return config
    if config is not None and not isinstance(config, (str, os.PathLike)):
        raise TypeError(f"config must be a Config, a str or a path (got {type(config).__name__})")
    return load_config(config, overrides)


def _actions(actions, n: int) -> np.ndarray:
    """(n,) steering fractions from one action a car ((1,) or a scalar for n = 1, (n, 1) or
    (n,) for n cars); ValueError naming `actions` for another shape, a non-number or NaN (an
    infinite fraction clips to full lock, as any beyond [-1, 1])."""
    try:
        values = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"actions must be numbers, one a car (got {actions!r})") from None
    if values.size != n or values.ndim > 2 or (values.ndim == 2 and values.shape[1] != 1):
        raise ValueError(
            f"actions must hold one steering fraction a car, {n} in all, shaped ({n}, 1) or "
            f"({n},) (got shape {values.shape})"
        )
    values = values.reshape(n)
    if np.isnan(values).any():
        raise ValueError(f"actions must not be NaN (got {values.tolist()})")
    return values


MAX_ENVS = MAX_POPULATION
"""Cars of one TrackVectorEnv: as many as a population (api.simulation's capacity)."""


class TrackEnv(gymnasium.Env):
    """One car on one track, or on a track set (`tracks=`, one track drawn each reset); see
    the module docstring for the spaces, the reward and the sets."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}

    def __init__(
        self,
        track: str | os.PathLike | None = None,
        config: Config | str | os.PathLike | None = None,
        overrides: list[str] | tuple[str, ...] = (),
        render_mode: str | None = None,
        *,
        tracks: str | os.PathLike | None = None,
        held_out: bool = False,
        cache_size: int = DEFAULT_CACHE,
        observation_dtype: type | str = np.float32,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = ", ".join(self.metadata["render_modes"])
            raise ValueError(f"render_mode must be one of {modes} or None (got {render_mode!r})")
        try:  # (np.dtype(None) would be float64)
            dtype = None if observation_dtype is None else np.dtype(observation_dtype)
        except TypeError:
            dtype = None
        if dtype is None or dtype.name not in OBSERVATION_DTYPES:
            raise ValueError(
                f"observation_dtype must be np.float32 or np.float64 (got {observation_dtype!r})"
            )
        cfg = _config(config, overrides)
        if tracks is None:
            if held_out is not False or cache_size != DEFAULT_CACHE:
                raise ValueError("held_out and cache_size go with tracks=, a track set")
            name = DEFAULT_TRACK if track is None else track
            setup = build_setup(cfg, load_track(str(name), vehicle_params(cfg)))
            self._start(cfg, setup, Simulation(setup, 1), None, render_mode, dtype)
        else:
            if track is not None:
                raise ValueError("give track (one track) or tracks (a set), not both")
            track_set = TrackSet(set_loaders(tracks, cfg, bool(held_out)), cfg, cache_size)
            first = track_set.take(0)  # loaded now: a bad set or option fails here, at once
            self._start(cfg, first.setup, first, track_set, render_mode, dtype)
            self._index = 0

    def _start(
        self,
        config: Config,
        setup: Setup,
        simulation: Simulation | None,
        track_set: TrackSet | None,
        render_mode: str | None,
        dtype: np.dtype,
    ) -> None:
        """What every environment holds; `setup` is any of its tracks' (the spaces and the
        network do not depend on the track), `simulation` None until a car's first reset."""
        self.config = config
        self.simulation = simulation
        self.render_mode = render_mode
        self._set = track_set
        self._index: int | None = None  # the set's track `simulation` is of
        beams = setup.sensor.beams
        low = np.zeros(setup.sensor.inputs, dtype=dtype)
        high = np.ones_like(low)
        if setup.sensor.goal_bearing:
            low[beams:] = -setup.sensor.bearing_gain
            high[beams:] = setup.sensor.bearing_gain
        self.observation_space = spaces.Box(low, high, dtype=dtype)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self._genes = np.zeros((1, setup.network.n_genes))  # unused: the action steers
        self._episode: Episode | None = None
        self._ranges: np.ndarray | None = None
        self._trail: list[np.ndarray] = []
        self._renderer = None
        self._window = None

    def _sibling(self) -> TrackEnv:
        """Another car on this environment's track set, sharing its cache of simulations (a
        vector environment's); it takes a track at its first reset."""
        assert self._set is not None and self.simulation is not None
        car = TrackEnv.__new__(TrackEnv)
        car._start(
            self.config, self.simulation.setup, None, self._set, None,
            self.observation_space.dtype,
        )  # fmt: skip
        return car

    @property
    def track_names(self) -> tuple[str, ...] | None:
        """The names of the set's tracks, in order (their indices); None without a set."""
        return None if self._set is None else self._set.names

    # ---------------------------------------------------------------- the episode

    def _observe(self, states: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        inputs = self.simulation.network_inputs(states, ranges)[0]
        space = self.observation_space
        return np.clip(inputs, space.low, space.high).astype(space.dtype)

    def _info(self) -> dict[str, Any]:
        episode = self._episode
        assert episode is not None
        total = self.simulation.total
        info = {
            "progress_fraction": float(episode.best[0] / total) if total > 0 else 1.0,
            "success": bool(episode.success[0]),
            "collided": bool(episode.collided[0]),
            "ticks": int(episode.ticks[0]),
        }
        if self._set is not None:
            info["track"] = self._set.names[self._index]
        return info

    def _use(self, index: int) -> None:
        """Drive on track `index` of the set from now on."""
        if index == self._index and self.simulation is not None:
            return
        simulation = self._set.take(index)  # (first: giving back may drop the one asked for)
        if self.simulation is not None and self._index is not None:
            self._set.give(self._index, self.simulation)
        self.simulation, self._index = simulation, index
        self._renderer = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
            raise TypeError(f"seed must be a whole number or None (got {seed!r})")
        if seed is not None and seed < 0:
            raise ValueError(f"seed must be >= 0 (got {seed})")
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"options must be a dict or None (got {options!r})")
        super().reset(seed=seed)
        options = {} if options is None else options
        if self._set is not None:
            if "track" in options:
                index = self._set.index(options["track"])
            else:
                index = int(self.np_random.integers(len(self._set.names)))
            self._use(index)
        elif "track" in options:
            raise ValueError("options['track'] picks a track of a set: give tracks=")
        if "noise" in options:
            noise = options["noise"]
            if not isinstance(noise, np.random.SeedSequence):
                raise TypeError(
                    f"options['noise'] must be a numpy SeedSequence (got {type(noise).__name__})"
                )
        else:
            noise = np.random.SeedSequence(int(self.np_random.integers(0, 2**63)))
        self._episode = self.simulation.begin(self._genes, [noise])
        self._ranges = self.simulation.sense(self._episode)
        self._trail = [self._episode.states[0, :2].copy()]
        observation = self._observe(self._episode.states, self._ranges)
        if self.render_mode == "human":
            self.render()
        return observation, self._info()

    def step(self, action):
        episode = self._episode
        if episode is None or episode.done:
            raise RuntimeError("call reset() before step(), and again after an episode ends")
        fraction = float(np.clip(_actions(action, 1)[0], -1, 1))
        before = float(episode.best[0])
        steering = np.array([fraction * self.simulation.setup.vehicle.max_steer])
        tick = self.simulation.tick(episode, ranges=self._ranges, steering=steering)
        self._trail.append(tick.states[0, :2].copy())
        total = self.simulation.total
        reward = (float(episode.best[0]) - before) / total if total > 0 else 0.0
        collided, reached = bool(tick.collided[0]), bool(tick.reached[0])
        if collided:
            reward -= COLLISION_PENALTY
        terminated = collided or reached
        truncated = not terminated and bool(tick.stalled[0] or tick.capped[0])
        if episode.done:  # the last pose's readings, noise-free (no draw after the end)
            self._ranges = self.simulation.measure(episode.states[:1])
        else:
            self._ranges = self.simulation.sense(episode)
        observation = self._observe(episode.states, self._ranges)
        if self.render_mode == "human":
            self.render()
        return observation, reward, terminated, truncated, self._info()

    # ---------------------------------------------------------------- drawing

    def _frame(self) -> np.ndarray:
        from symnav.app.media import display

        display.ensure_video_driver()
        pygame = display.import_pygame()

        from symnav.app.media.record import Framer
        from symnav.app.media.render import Renderer

        setup = self.simulation.setup
        if self._renderer is None:
            self._renderer = Renderer(setup.track)
        episode = self._episode
        if episode is None:
            snapshot = None
        else:
            framer = Framer(setup, self.simulation.total)
            snapshot = framer.snapshot(
                int(episode.tick),
                episode.states[0],
                None if self._ranges is None else self._ranges[0],
                float(episode.best[0]),
                np.array(self._trail),
                crashed=bool(episode.collided[0]),
            )
        surface = self._renderer.draw(snapshot)
        return np.ascontiguousarray(pygame.surfarray.array3d(surface).transpose(1, 0, 2))

    def render(self):
        if self.render_mode is None:
            gymnasium.logger.warn("render() without a render_mode: give render_mode='rgb_array'")
            return None
        frame = self._frame()
        if self.render_mode == "rgb_array":
            return frame
        from symnav.app.media import display

        pygame = display.import_pygame()

        if self._window is None:
            pygame.display.init()
            self._window = pygame.display.set_mode(frame.shape[1::-1])
            pygame.display.set_caption(f"symnav {self.simulation.setup.track.name}")
        pygame.surfarray.blit_array(self._window, frame.transpose(1, 0, 2))
        pygame.event.pump()
        pygame.display.flip()
        return None

    def close(self):
        if self._window is not None:
            from symnav.app.media import display

            display.import_pygame().display.quit()
            self._window = None


class TrackVectorEnv(gymnasium.vector.VectorEnv):
    """`num_envs` cars of symnav/Track-v0 in one world, stepped by one `Simulation.tick` a call.

    Each car is its own environment: the same spaces, rewards and ends as TrackEnv, and with
    the same seeds and actions the same results as `num_envs` TrackEnvs (tested against
    Gymnasium's SyncVectorEnv). Autoreset is Gymnasium's next-step mode: a car whose episode
    ended at one call starts again at the next, which returns its reset observation with
    reward 0 and its action unused. `reset(seed=s)` seeds car i with s + i, as SyncVectorEnv
    seeds its environments.

    With `tracks=` each car drives its own track of the set, drawn at each of its resets (and
    autoresets) from its own generator: each car is then a TrackEnv of its own, with its own
    world (cars on different tracks cannot share one), sharing the set's cache of built
    simulations, and the cars are stepped one after the other. The results are those of
    SyncVectorEnv over TrackEnv(tracks=...) (tested); the batching of one world is lost.
    `reset(options=...)` passes the options to every car (`{"track": t}`: all on track t).
    """

    metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        track: str | os.PathLike | None = None,
        config: Config | str | os.PathLike | None = None,
        overrides: list[str] | tuple[str, ...] = (),
        render_mode: str | None = None,
        *,
        tracks: str | os.PathLike | None = None,
        held_out: bool = False,
        cache_size: int = DEFAULT_CACHE,
        observation_dtype: type | str = np.float32,
    ):
        if render_mode is not None:
            raise ValueError("the vector environment does not render; render a TrackEnv")
        if isinstance(num_envs, bool) or not isinstance(num_envs, int):
            raise TypeError(f"num_envs must be a whole number (got {num_envs!r})")
        if not 1 <= num_envs <= MAX_ENVS:
            raise ValueError(f"num_envs must be between 1 and {MAX_ENVS} (got {num_envs})")
        one = TrackEnv(
            track, config, overrides, tracks=tracks, held_out=held_out, cache_size=cache_size,
            observation_dtype=observation_dtype,
        )  # fmt: skip
        self.num_envs = num_envs
        self.single_observation_space = one.observation_space
        self.single_action_space = one.action_space
        self.observation_space = gymnasium.vector.utils.batch_space(one.observation_space, num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(one.action_space, num_envs)
        self.render_mode = None
        self._ended = np.zeros(num_envs, dtype=bool)
        self._cars: list[TrackEnv] | None = None
        self._started = False  # (the cars of a set: reset once)
        if tracks is not None:  # one TrackEnv a car, on its own track
            self._cars = [one] + [one._sibling() for _ in range(num_envs - 1)]
            return
        self.simulation = Simulation(one.simulation.setup, num_envs)
        self._genes = np.zeros((num_envs, one.simulation.setup.network.n_genes))
        self._rngs: list[np.random.Generator] = []
        self._episode: Episode | None = None
        self._ranges = np.zeros((num_envs, one.simulation.setup.sensor.beams))

    def _noise(self, car: int) -> np.random.SeedSequence:
        return np.random.SeedSequence(int(self._rngs[car].integers(0, 2**63)))

    def _observations(self) -> np.ndarray:
        assert self._episode is not None
        inputs = self.simulation.network_inputs(self._episode.states, self._ranges)
        space = self.single_observation_space
        return np.clip(inputs, space.low, space.high).astype(space.dtype)

    def _info(self) -> dict[str, Any]:
        episode = self._episode
        assert episode is not None
        total = self.simulation.total
        fraction = episode.best / total if total > 0 else np.ones(self.num_envs)
        info = {
            "progress_fraction": fraction.astype(np.float64),
            "success": episode.success.copy(),
            "collided": episode.collided.copy(),
            "ticks": episode.ticks.astype(np.int64),
        }
        # Gymnasium's vector convention: "_key" says which environments carry `key`.
        return info | {f"_{key}": np.ones(self.num_envs, dtype=bool) for key in list(info)}

    def _sense(self, ended: np.ndarray) -> None:
        """Readings of every car: noisy for those driving, noise-free at the last pose of those
        whose episode has just `ended`."""
        episode = self._episode
        assert episode is not None
        if episode.active.size:
            self._ranges[episode.active] = self.simulation.sense(episode)
        if ended.size:
            self._ranges[ended] = self.simulation.measure(episode.states[ended])

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        if seed is None or (isinstance(seed, int) and not isinstance(seed, bool)):
            seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        elif isinstance(seed, (list, tuple)):
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"{self.num_envs} environments need as many seeds")
        else:
            raise TypeError(f"seed must be a whole number, a list of them or None (got {seed!r})")
        for s in seeds:
            if s is not None and (isinstance(s, bool) or not isinstance(s, int) or s < 0):
                raise ValueError(f"each seed must be a whole number >= 0 or None (got {s!r})")
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"options must be a dict or None (got {options!r})")
        if self._cars is not None:
            return self._reset_cars(seeds, options)
        if options is not None and "track" in options:
            raise ValueError("options['track'] picks a track of a set: give tracks=")
        if not self._rngs:  # as a TrackEnv's first reset: unseeded ones from fresh entropy
            self._rngs = [gymnasium.utils.seeding.np_random(s)[0] for s in seeds]
        else:  # seeded ones start again; the others go on with their generator
            for i, s in enumerate(seeds):
                if s is not None:
                    self._rngs[i] = gymnasium.utils.seeding.np_random(s)[0]
        noise = [self._noise(i) for i in range(self.num_envs)]
        self._episode = self.simulation.begin(self._genes, noise)
        self._ended[:] = False
        self._sense(np.empty(0, dtype=np.intp))
        return self._observations(), self._info()

    def step(self, actions):
        if self._cars is not None:
            return self._step_cars(actions)
        episode = self._episode
        if episode is None:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        actions = _actions(actions, n)
        reward = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        restarting = np.flatnonzero(self._ended)
        before = episode.best.copy()
        driving = episode.active.copy()
        if driving.size:
            fractions = np.clip(actions[driving], -1.0, 1.0)
            steering = fractions * self.simulation.setup.vehicle.max_steer
            tick = self.simulation.tick(episode, ranges=self._ranges[driving], steering=steering)
            total = self.simulation.total
            gain = (episode.best[driving] - before[driving]) / total if total > 0 else 0.0
            reward[driving] = gain - COLLISION_PENALTY * tick.collided
            terminated[driving] = tick.collided | tick.reached
            truncated[driving] = ~terminated[driving] & (tick.stalled | tick.capped)
        if restarting.size:
            self.simulation.restart(episode, restarting, [self._noise(i) for i in restarting])
        self._ended[:] = terminated | truncated
        self._sense(np.flatnonzero(self._ended))
        return self._observations(), reward, terminated, truncated, self._info()

    # ---------------------------------------------------------------- a track set's cars

    def _reset_cars(self, seeds: list[int | None], options: dict | None):
        assert self._cars is not None
        observations, infos = [], {}
        for i, (car, seed) in enumerate(zip(self._cars, seeds)):
            observation, info = car.reset(seed=seed, options=options)
            observations.append(observation)
            infos = self._add_info(infos, info, i)
        self._ended[:] = False
        self._started = True
        return np.stack(observations), infos

    def _step_cars(self, actions):
        assert self._cars is not None
        if not self._started:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        actions = _actions(actions, n).reshape(n, 1)
        reward = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        observations, infos = [], {}
        for i, car in enumerate(self._cars):
            if self._ended[i]:  # next-step autoreset: its action is not used
                observation, info = car.reset()
            else:
                observation, reward[i], terminated[i], truncated[i], info = car.step(actions[i])
            observations.append(observation)
            infos = self._add_info(infos, info, i)
        self._ended[:] = terminated | truncated
        return np.stack(observations), reward, terminated, truncated, infos


if ENV_ID not in gymnasium.registry or gymnasium.registry[ENV_ID].vector_entry_point is None:
    gymnasium.registry.pop(ENV_ID, None)
    gymnasium.register(
        id=ENV_ID,
        entry_point="symnav.app.gym_env:TrackEnv",
        vector_entry_point="symnav.app.gym_env:TrackVectorEnv",
    )
