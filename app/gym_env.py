"""`symnav/Track-v0`: one car on one track as a Gymnasium environment.

Importing this module registers the id; `gymnasium.make("symnav.app.gym_env:symnav/Track-v0")`
imports it by itself. The world, sensor, vehicle and episode rules are training's: each step is
one `Simulation.tick` (agents/episode.py), with the steering given instead of a network's.

- Observation: what the network sees, `Simulation.network_inputs`: each beam's range over the
  sensor's range, in [0, 1] (and the goal bearing over pi, in [-1, 1], with
  `sensor.goal_bearing`), float32. Noise comes from the environment's own generator, seeded by
  `reset(seed=...)`.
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
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from symnav.agents.episode import Episode, Simulation
from symnav.app.config import Config, load_config
from symnav.app.train import build_setup, load_track, vehicle_params

ENV_ID = "symnav/Track-v0"
COLLISION_PENALTY = 1.0
"""Subtracted from the reward of the tick that ends an episode in a wall: as large as a whole
successful episode's reward, so that a crash never pays."""


class TrackEnv(gymnasium.Env):
    """One car on one track; see the module docstring for the spaces and the reward."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}

    def __init__(
        self,
        track: str | os.PathLike = "map6",
        config: Config | str | os.PathLike | None = None,
        overrides: list[str] | tuple[str, ...] = (),
        render_mode: str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = ", ".join(self.metadata["render_modes"])
            raise ValueError(f"render_mode must be one of {modes} or None (got {render_mode!r})")
        if isinstance(config, Config):
            if overrides:
                raise ValueError("give overrides with a config file or none, not with a Config")
            cfg = config
        else:
            cfg = load_config(None if config is None else Path(config), tuple(overrides))
        self.config = cfg
        setup = build_setup(cfg, load_track(str(track), vehicle_params(cfg)))
        self.simulation = Simulation(setup, 1)
        self.render_mode = render_mode
        beams = setup.sensor.beams
        low = np.zeros(setup.sensor.inputs, dtype=np.float32)
        if setup.sensor.goal_bearing:
            low[beams:] = -1.0
        self.observation_space = spaces.Box(low, np.ones_like(low), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self._genes = np.zeros((1, setup.network.n_genes))  # unused: the action steers
        self._episode: Episode | None = None
        self._ranges: np.ndarray | None = None
        self._trail: list[np.ndarray] = []
        self._renderer = None
        self._window = None

    # ---------------------------------------------------------------- the episode

    def _observe(self, states: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        inputs = self.simulation.network_inputs(states, ranges)[0]
        return np.clip(inputs, self.observation_space.low, self.observation_space.high).astype(
            np.float32
        )

    def _info(self) -> dict[str, Any]:
        episode = self._episode
        assert episode is not None
        total = self.simulation.total
        return {
            "progress_fraction": float(episode.best[0] / total) if total > 0 else 1.0,
            "success": bool(episode.success[0]),
            "collided": bool(episode.collided[0]),
            "ticks": int(episode.ticks[0]),
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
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
        fraction = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1, 1))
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
        from symnav.app import display

        display.ensure_video_driver()
        pygame = display.import_pygame()

        from symnav.app.record import Framer
        from symnav.app.render import Renderer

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
        from symnav.app import display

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
            from symnav.app import display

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
    """

    metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        track: str | os.PathLike = "map6",
        config: Config | str | os.PathLike | None = None,
        overrides: list[str] | tuple[str, ...] = (),
        render_mode: str | None = None,
    ):
        if render_mode is not None:
            raise ValueError("the vector environment does not render; render a TrackEnv")
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a whole number >= 1 (got {num_envs!r})")
        one = TrackEnv(track, config, overrides)
        self.num_envs = num_envs
        self.single_observation_space = one.observation_space
        self.single_action_space = one.action_space
        self.observation_space = gymnasium.vector.utils.batch_space(one.observation_space, num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(one.action_space, num_envs)
        self.simulation = Simulation(one.simulation.setup, num_envs)
        self.render_mode = None
        self._genes = np.zeros((num_envs, one.simulation.setup.network.n_genes))
        self._rngs: list[np.random.Generator] = []
        self._episode: Episode | None = None
        self._ranges = np.zeros((num_envs, one.simulation.setup.sensor.beams))
        self._ended = np.zeros(num_envs, dtype=bool)

    def _noise(self, car: int) -> np.random.SeedSequence:
        return np.random.SeedSequence(int(self._rngs[car].integers(0, 2**63)))

    def _observations(self) -> np.ndarray:
        assert self._episode is not None
        inputs = self.simulation.network_inputs(self._episode.states, self._ranges)
        space = self.single_observation_space
        return np.clip(inputs, space.low, space.high).astype(np.float32)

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
        if seed is None or isinstance(seed, int):
            seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"{self.num_envs} environments need as many seeds")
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
        episode = self._episode
        if episode is None:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        actions = np.asarray(actions, dtype=np.float64).reshape(n, -1)[:, 0]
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


if ENV_ID not in gymnasium.registry or gymnasium.registry[ENV_ID].vector_entry_point is None:
    gymnasium.registry.pop(ENV_ID, None)
    gymnasium.register(
        id=ENV_ID,
        entry_point="symnav.app.gym_env:TrackEnv",
        vector_entry_point="symnav.app.gym_env:TrackVectorEnv",
    )
