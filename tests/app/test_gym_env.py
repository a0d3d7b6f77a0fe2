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


def test_the_goal_bearing_is_the_last_observation_within_its_gain():
    env = TrackEnv("map6", overrides=["sensor.goal_bearing=true"])
    assert env.observation_space.shape == (26,)
    assert env.observation_space.low[-1] == -16.0 and env.observation_space.high[-1] == 16.0
    assert env.observation_space.low[0] == 0.0
    env = TrackEnv("map6", overrides=["sensor.goal_bearing=true", "sensor.bearing_gain=1"])
    assert env.observation_space.low[-1] == -1.0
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
    with pytest.raises(ValueError, match=r"num_envs must be between 1 and 20000 \(got 0\)"):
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


# ---------------------------------------------------------------- track sets

SET = "generated:6:0,lane_widths=70-120"  # six tracks of lane widths drawn from 70-120 px


def _drawn_tracks(env: TrackEnv, seed: int, resets: int) -> list[str]:
    names = [env.reset(seed=seed)[1]["track"]]
    names += [env.reset()[1]["track"] for _ in range(resets - 1)]
    return names


def test_a_seed_gives_one_sequence_of_tracks_from_the_envs_own_generator():
    env = TrackEnv(tracks=SET)
    names = env.track_names
    assert names == tuple(f"generated-{s}+lane_widths=70-120" for s in range(6))
    # What reset draws, done by hand: the track's index, then the noise seed, a reset each.
    rng = gymnasium.utils.seeding.np_random(5)[0]
    expected = []
    for _ in range(8):
        expected.append(names[int(rng.integers(6))])
        rng.integers(0, 2**63)
    np.random.seed(0)  # global state is never used
    assert _drawn_tracks(env, 5, 8) == expected
    np.random.seed(1)
    assert _drawn_tracks(TrackEnv(tracks=SET), 5, 8) == expected
    assert _drawn_tracks(env, 5, 8) == expected  # seeded again: the same sequence
    assert _drawn_tracks(env, 6, 8) != expected
    first = TrackEnv(tracks=SET, overrides=["sensor.model=lidar"])
    again = TrackEnv(tracks=SET, overrides=["sensor.model=lidar"])
    actions = np.random.default_rng(0).uniform(-1, 1, (60, 1)).astype(np.float32)
    for _ in range(3):  # the same tracks, noise and observations to the bit
        a, b = _episode(first, 9, actions), _episode(again, 9, actions)
        assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def test_the_checker_passes_on_a_track_set():
    env = gymnasium.make(ENV_ID, tracks="generated:3:0,branches=1,lane_widths=70-120").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)
    assert env.reset(seed=0)[1]["track"] in env.track_names


def test_options_pick_a_track_and_the_noise_and_draw_nothing():
    env = TrackEnv(tracks=SET, overrides=["sensor.model=lidar"])
    assert env.reset(options={"track": 3})[1]["track"] == env.track_names[3]
    assert env.reset(options={"track": env.track_names[4]})[1]["track"] == env.track_names[4]
    assert env.reset(options={"track": np.int64(2)})[1]["track"] == env.track_names[2]
    noise = np.random.SeedSequence(123)
    one, _ = env.reset(options={"track": 1, "noise": noise})
    two, _ = env.reset(options={"track": 1, "noise": noise})
    other, _ = env.reset(options={"track": 1, "noise": np.random.SeedSequence(124)})
    assert np.array_equal(one, two) and not np.array_equal(one, other)
    plain = _drawn_tracks(TrackEnv(tracks=SET), 5, 4)
    env.reset(seed=5)
    env.reset(options={"track": 0, "noise": noise})  # draws nothing from the generator
    assert [env.reset()[1]["track"] for _ in range(3)] == plain[1:]


def test_built_simulations_are_kept_by_track_within_the_bound():
    env = TrackEnv(tracks=SET, cache_size=1)
    built = []
    for track in (1, 0, 1, 1, 2, 0):
        env.reset(options={"track": track})
        built.append(env._set.built)
    # 0 is built at once; one given-back simulation is kept: 1 comes back, 0 is dropped for 2.
    assert built == [2, 2, 2, 2, 3, 4]
    unbounded = TrackEnv(tracks=SET)
    for track in (1, 0, 1, 2, 0, 2, 1):
        unbounded.reset(options={"track": track})
    assert unbounded._set.built == 3


@pytest.mark.parametrize("overrides", [[], ["sensor.model=lidar", "sensor.goal_bearing=true"]])
def test_observations_stay_in_the_space_on_every_lane_width(overrides):
    env = TrackEnv(tracks=SET, overrides=overrides)
    lanes = MODELS[env.config.sensor.model][1]
    rng = np.random.default_rng(0)
    widths = set()
    for track in range(len(env.track_names)):
        observation, _ = env.reset(seed=track, options={"track": track})
        setup = env.simulation.setup
        widths.add(setup.track.lane_width)
        assert setup.sensor.max_range == lanes * setup.track.lane_width
        assert env.observation_space.shape == (setup.sensor.inputs,)
        seen = [observation]
        for _ in range(200):
            action = rng.uniform(-0.3, 0.3, 1).astype(np.float32)
            observation, _, terminated, truncated, _ = env.step(action)
            seen.append(observation)
            if terminated or truncated:
                break
        assert all(env.observation_space.contains(o) for o in seen)
        assert max(float(o[: setup.sensor.beams].max()) for o in seen) == 1.0  # a free beam
    assert len(widths) >= 4  # the set's tracks do differ


def test_generated_sets_train_on_symnav_trains_seeds_unless_held_out():
    from symnav.app.setup.track_sets import TrainingSet, track_loaders

    trained = TrainingSet(("generated:3,branches=2",), run_seed=4).loaders(0)
    env = TrackEnv(tracks="generated:3,branches=2", overrides=["run.seed=4"])
    assert env.track_names == tuple(name for name, _ in trained)
    held_out = TrackEnv(tracks="generated:3,branches=2", held_out=True).track_names
    assert held_out == tuple(name for name, _ in track_loaders("generated:3,branches=2"))
    assert held_out[0] == "generated-4294967296+branches=2"
    assert not set(held_out) & set(env.track_names)


def test_folders_and_list_files_are_sets(tmp_path):
    (tmp_path / "list.txt").write_text("# two built-ins\nmap1\nmap2\n", encoding="utf-8")
    env = TrackEnv(tracks=tmp_path / "list.txt")
    assert env.track_names == ("map1", "map2")
    assert env.reset(options={"track": "map2"})[1]["track"] == "map2"
    assert env.simulation.setup.track.name == "map2"
    assert TrackEnv(tracks="map1").track_names == ("map1",)


def test_a_set_renders_each_episodes_track():
    env = TrackEnv(tracks=SET, render_mode="rgb_array")
    sizes = []
    for track in (0, 1):
        env.reset(options={"track": track})
        sizes.append(env.render().shape)
    assert sizes[0] != sizes[1]  # other lane widths, other worlds


def test_float64_observations_are_the_float32_ones_unrounded():
    wide = TrackEnv("map6", observation_dtype=np.float64)
    assert wide.observation_space.dtype == np.float64
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gymnasium.make(ENV_ID, track="map6", observation_dtype="float64").unwrapped)
    narrow = TrackEnv("map6")
    a, b = wide.reset(seed=0)[0], narrow.reset(seed=0)[0]
    assert a.dtype == np.float64 and np.array_equal(a.astype(np.float32), b)
    setup = wide.simulation.setup
    assert np.array_equal(a, wide.simulation.network_inputs(wide._episode.states, wide._ranges)[0])
    assert setup.track.name == "map6" and TrackEnv().simulation.setup.track.name == "map6"


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"tracks": "generated:0"}, ValueError,
         "tracks: N must be between 1 and 10000 (got 'generated:0')"),
        ({"tracks": "generated:2,wide"}, ValueError,
         "tracks: unknown generator option 'wide' (valid: branches, steps, lane_widths, "
         "both_sides; got 'generated:2,wide')"),
        ({"tracks": "generated:2:0,lane_widths=50-70"}, ValueError,
         "tracks: generated-0+lane_widths=50-70: lane_widths: the low end 50 px leaves no room "
         "for obstacles; the narrowest lane the generator can use is 68.75 px (a gap of the "
         "car's width 20 px + gap_margin 35 px beside an obstacle 20 % of the lane deep)"),
        ({"tracks": "generted:3"}, ValueError,
         "tracks: no built-in track or file named 'generted:3' (built-ins: map1, map2, map3, "
         "map4, map5, map6, map7, map8, map9, map10, map10-tight)"),
        ({"tracks": " "}, ValueError,
         "tracks: expected generated:N, a folder, a list file or a track (got '')"),
        ({"tracks": 3}, TypeError, "tracks must be a track set, a str (got int)"),
        ({"track": "map1", "tracks": "generated:2"}, ValueError,
         "give track (one track) or tracks (a set), not both"),
        ({"tracks": "generated:2", "cache_size": -1}, ValueError,
         "cache_size must be >= 0 simulations (got -1)"),
        ({"held_out": True}, ValueError, "held_out and cache_size go with tracks=, a track set"),
        ({"observation_dtype": np.int32}, ValueError,
         "observation_dtype must be np.float32 or np.float64 (got <class 'numpy.int32'>)"),
        ({"observation_dtype": None}, ValueError,
         "observation_dtype must be np.float32 or np.float64 (got None)"),
    ],
)  # fmt: skip
def test_bad_sets_are_refused_in_one_line(kwargs, error, message):
    with pytest.raises(error) as caught:
        TrackEnv(**kwargs)
    assert str(caught.value) == message
    with pytest.raises(error):
        TrackVectorEnv(2, **kwargs)


def test_bad_reset_options_are_refused():
    env = TrackEnv(tracks=SET)
    for choice in ("map1", 6, -1, True, 1.0):
        with pytest.raises(ValueError) as caught:
            env.reset(options={"track": choice})
        assert str(caught.value) == (
            f"options['track'] must name a track of the set or be an index from 0 to 5 "
            f"(got {choice!r})"
        )
    with pytest.raises(TypeError, match=r"options\['noise'\] must be a numpy SeedSequence"):
        env.reset(options={"noise": 3})
    with pytest.raises(ValueError, match=r"options\['track'\] picks a track of a set"):
        TrackEnv("map1").reset(options={"track": 0})
    with pytest.raises(ValueError, match=r"options\['track'\] picks a track of a set"):
        TrackVectorEnv(2, "map1").reset(options={"track": 0})


def test_the_vector_env_on_a_set_equals_sync_single_envs_to_the_bit():
    """Every car draws its own track at each (auto)reset, as a SyncVectorEnv's TrackEnvs do."""
    n, overrides, tracks = 4, ["sensor.model=lidar"], "generated:5:0,lane_widths=70-120"
    native = gymnasium.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", tracks=tracks,
        overrides=overrides,
    )  # fmt: skip
    sync = gymnasium.vector.SyncVectorEnv(
        [lambda: gymnasium.make(ENV_ID, tracks=tracks, overrides=overrides) for _ in range(n)]
    )
    assert native.single_observation_space == sync.single_observation_space
    ours, theirs = native.reset(seed=3), sync.reset(seed=3)
    assert np.array_equal(ours[0], theirs[0])
    assert set(ours[1]) == set(theirs[1]) and "track" in ours[1]
    for key in ours[1]:
        assert np.array_equal(ours[1][key], theirs[1][key]), key
    rng = np.random.default_rng(2)
    ends, pairs = 0, set()
    for _ in range(400):
        actions = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
        ours, theirs = native.step(actions), sync.step(actions)
        for mine, other in zip(ours[:4], theirs[:4]):
            assert np.array_equal(mine, other)
        assert set(ours[4]) == set(theirs[4])
        for key in ours[4]:
            assert np.array_equal(ours[4][key], theirs[4][key]), key
        ends += int(np.sum(ours[2] | ours[3]))
        pairs |= set(enumerate(ours[4]["track"]))
    assert ends > 20  # many autoresets
    assert len({track for _, track in pairs}) >= 4  # the cars drove several tracks
    assert len({car for car, _ in pairs}) == n and len(pairs) > n  # each car changed track
    with pytest.raises(RuntimeError, match="call reset"):
        TrackVectorEnv(2, tracks=tracks).step(np.zeros((2, 1), dtype=np.float32))


@pytest.mark.parametrize(
    ("actions", "message"),
    [
        ([], "actions must hold one steering fraction a car, 3 in all"),
        (np.zeros((3, 3)), r"got shape \(3, 3\)"),
        ([0.1, 0.2], r"got shape \(2,\)"),
        ([np.nan, 0.0, 0.0], "actions must not be NaN"),
        ("left", "actions must be numbers, one a car"),
    ],
)
def test_a_bad_action_is_refused_naming_the_actions(actions, message):
    env = TrackVectorEnv(num_envs=3)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(actions)
    env.step(np.zeros((3, 1)))  # the env is unharmed
    single = TrackEnv("map6")
    single.reset(seed=0)
    with pytest.raises(ValueError, match="actions must not be NaN"):
        single.step([np.nan])


@pytest.mark.parametrize(
    ("make", "error", "message"),
    [
        (
            lambda: TrackVectorEnv(num_envs=10**9),
            ValueError,
            "num_envs must be between 1 and 20000",
        ),
        (lambda: TrackVectorEnv(num_envs=2.0), TypeError, "num_envs must be a whole number"),
        (lambda: TrackVectorEnv(num_envs=2).reset(seed="a"), TypeError, "seed must be a whole"),
        (lambda: TrackVectorEnv(num_envs=2).reset(seed=[1, -1]), ValueError, "each seed must"),
    ],
)
def test_vector_env_arguments_are_checked(make, error, message):
    with pytest.raises(error, match=message):
        make()
