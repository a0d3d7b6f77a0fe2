"""symnav/Track-v0: Gymnasium's checker, determinism, the reward and the episode's ends."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from symnav.app.gym_env import COLLISION_PENALTY, ENV_ID, TrackEnv, TrackVectorEnv
from symnav.physics.sensors import MODELS
from symnav.tracks import builtin


@pytest.mark.parametrize("track", builtin.names())
@pytest.mark.parametrize("model", sorted(MODELS))
def test_the_checker_passes_with_warnings_as_errors(track, model):
    env = gymnasium.make(ENV_ID, track=track, overrides=[f"sensor.model={model}"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_the_checker_passes_on_the_rendered_env_and_frames_are_images():
    env = gymnasium.make(ENV_ID, track="map2", render_mode="rgb_array").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)
    env.reset(seed=0)
    env.step(np.array([0.3], dtype=np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5  # a drawing, not a blank


def _episode(env: TrackEnv, seed: int, actions: np.ndarray) -> list[np.ndarray]:
    observation, _ = env.reset(seed=seed)
    seen = [observation]
    for action in actions:
        observation, _, terminated, truncated, _ = env.step(action)
        seen.append(observation)
        if terminated or truncated:
            break
    return seen


def test_same_seed_and_actions_give_the_same_observations_to_the_bit():
    actions = np.random.default_rng(0).uniform(-1, 1, (300, 1)).astype(np.float32)
    env = TrackEnv("map6", overrides=["sensor.model=lidar"])  # a noisy sensor
    first = _episode(env, 7, actions)
    again = _episode(TrackEnv("map6", overrides=["sensor.model=lidar"]), 7, actions)
    assert len(first) == len(again) and all(np.array_equal(a, b) for a, b in zip(first, again))
    other = _episode(env, 8, actions)
    assert not np.array_equal(first[0], other[0])  # another seed, other noise


def test_a_straight_successful_episode_sums_to_one():
    env = TrackEnv("map1")  # a straight corridor: steering 0 reaches the goal
    env.reset(seed=0)
    total, info, terminated, truncated = 0.0, {}, False, False
    while not (terminated or truncated):
        _, reward, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        total += reward
    assert terminated and not truncated
    assert info["success"] and not info["collided"] and info["progress_fraction"] == 1.0
    assert total == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(1, dtype=np.float32))


def test_a_collision_ends_the_episode_with_the_penalty():
    env = TrackEnv("map1")
    env.reset(seed=0)
    for _ in range(500):
        _, reward, terminated, truncated, info = env.step(np.ones(1, dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated and not truncated and info["collided"] and not info["success"]
    assert -COLLISION_PENALTY - 1e-12 <= reward < -COLLISION_PENALTY + 0.05


def test_the_tick_cap_truncates():
    env = TrackEnv("map6", overrides=["episode.max_ticks=5"])
    env.reset(seed=0)
    ends = [env.step(np.zeros(1, dtype=np.float32))[2:4] for _ in range(5)]
    assert ends[:4] == [(False, False)] * 4 and ends[4] == (False, True)


def test_the_goal_bearing_is_the_last_observation_in_minus_one_to_one():
    env = TrackEnv("map6", overrides=["sensor.goal_bearing=true"])
    assert env.observation_space.shape == (26,)
    assert env.observation_space.low[-1] == -1.0 and env.observation_space.low[0] == 0.0
    observation, _ = env.reset(seed=0)
    assert env.observation_space.contains(observation)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="render_mode must be one of rgb_array, human"):
        TrackEnv("map1", render_mode="ansi")


def test_pygame_waits_for_a_frame_and_make_imports_the_module_itself():
    code = (
        "import sys, gymnasium, numpy as np\n"
        "env = gymnasium.make('symnav.app.gym_env:symnav/Track-v0', track='map1')\n"
        "env.reset(seed=0); env.step(np.zeros(1, dtype=np.float32))\n"
        "assert 'pygame' not in sys.modules, 'pygame imported before a render'\n"
        "print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


@pytest.mark.parametrize("model", ["basic", "lidar"])
def test_the_native_vector_env_equals_sync_single_envs_to_the_bit(model):
    """Same seeds, same actions: the same observations, rewards and ends, car by car,
    across many next-step autoresets."""
    n, overrides = 6, [f"sensor.model={model}"]
    native = gymnasium.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", track="map2",
        overrides=overrides,
    )  # fmt: skip
    sync = gymnasium.vector.SyncVectorEnv(
        [lambda: gymnasium.make(ENV_ID, track="map2", overrides=overrides) for _ in range(n)]
    )
    assert native.single_observation_space == sync.single_observation_space
    assert native.single_action_space == sync.single_action_space
    first, _ = native.reset(seed=11)
    assert np.array_equal(first, sync.reset(seed=11)[0])
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(300):
        actions = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
        ours, theirs = native.step(actions), sync.step(actions)
        for mine, other in zip(ours[:4], theirs[:4]):
            assert np.array_equal(mine, other)
        ends += int(np.sum(ours[2] | ours[3]))
    assert ends > 20  # the comparison crossed many autoresets


def test_a_vector_car_starts_again_at_the_next_step_with_no_reward():
    env = gymnasium.make_vec(
        ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", track="map1"
    )
    start, _ = env.reset(seed=0)
    hard = np.array([[1.0], [0.0]], dtype=np.float32)  # car 0 into the wall, car 1 straight on
    for _ in range(200):
        _, reward, terminated, truncated, info = env.step(hard)
        if terminated[0]:
            break
    assert terminated[0] and info["collided"][0] and reward[0] < -0.9
    observation, reward, terminated, truncated, info = env.step(hard)
    assert reward[0] == 0.0 and not terminated[0] and not truncated[0]
    assert info["ticks"][0] == 0 and not info["collided"][0]
    assert info["ticks"][1] > 1  # the other car drove on
    np.testing.assert_allclose(observation[0], start[0], atol=0.05)  # the start pose again


def test_the_vector_env_refuses_what_it_cannot_do():
    with pytest.raises(ValueError, match="num_envs must be a whole number >= 1"):
        TrackVectorEnv(0, "map1")
    with pytest.raises(ValueError, match="does not render"):
        TrackVectorEnv(2, "map1", render_mode="rgb_array")
    with pytest.raises(RuntimeError, match="call reset"):
        TrackVectorEnv(2, "map1").step(np.zeros((2, 1), dtype=np.float32))


def test_the_vector_info_matches_sync_single_envs():
    n = 3
    native = TrackVectorEnv(n, "map1")
    sync = gymnasium.vector.SyncVectorEnv([lambda: TrackEnv("map1") for _ in range(n)])
    ours, theirs = native.reset(seed=2)[1], sync.reset(seed=2)[1]
    assert set(ours) == set(theirs)
    for key in ours:
        assert np.array_equal(ours[key], theirs[key]), key
    actions = np.zeros((n, 1), dtype=np.float32)
    ours, theirs = native.step(actions)[4], sync.step(actions)[4]
    assert set(ours) == set(theirs)
    for key in ours:
        assert np.array_equal(ours[key], theirs[key]), key
