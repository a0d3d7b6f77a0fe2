"""How long Stable-Baselines3 PPO takes to reach the goal once on symnav/Track-v0.

For each track and seed, trains PPO (``MlpPolicy``) on ``symnav/Track-v0`` and stops at the
first episode that reaches the goal (``info["success"]`` true at an episode's end), or when the
step budget ``--max-steps`` is spent. It prints one JSON line per (track, seed) on stdout and a
markdown table of all runs on stderr at the end (``--table`` prints it on stdout instead, after
the JSON lines).

Install (from the checkout)::

    pip install -e '.[rl]'      # the rl extra: stable-baselines3 and torch

Run::

    python examples/ppo_first_goal.py                          # map1, map3, map6; seed 0
    python examples/ppo_first_goal.py --tracks map1 --seeds 0 1 2 --max-steps 200000
    python examples/ppo_first_goal.py --tracks map6 --n-envs 16 --set sensor.model=lidar

PPO against a GA driver on the same held-out tracks::

    python examples/ppo_first_goal.py --held-out generated:50 --ga runs/RUN --max-steps 500000
    python examples/ppo_first_goal.py --held-out generated:50 --ga runs/RUN --no-ppo  # no SB3

With ``--held-out SET`` the script trains PPO for ``--max-steps`` steps (no stop at the first
goal) on the track set ``--train-tracks`` (``TrackEnv(tracks=...)``: a track drawn each episode;
by default the GA run's own training set, or ``generated:200``), then drives it and the GA
run's best chromosome on every track of the held-out ``SET`` with
``symnav.app.api.evaluate_policy``: the rules, noise draws (``--noise-seeds``, ``--eval-seed``)
and report of ``symnav evaluate RUN --tracks SET``. Both drive under the GA run's config.yaml
(its sensor, car and episode rules) and the ``--set`` overrides. ``generated:N`` without SEED
trains on the seeds ``symnav train --tracks`` draws from the config's ``run.seed`` and
evaluates on ``symnav evaluate``'s, from 2**32: the two never share a track. One JSON line per
driver (``"driver": "ga"`` or ``"ppo"``, with the PPO seed), then a table on stderr. The GA
network sees its inputs unrounded (``observation_dtype=np.float64``), so its numbers are
``symnav evaluate``'s on tracks of its training lane width; PPO sees the environment's float32
observations, as in training. ``--no-ppo`` drives the GA alone and needs no SB3.

What is measured
    ``env_steps`` is SB3's ``num_timesteps`` when training stops: the environment steps of all
    ``n_envs`` cars together, up to and including the vector step in which a car reached the
    goal. ``episodes`` counts the episodes that ended by then (on all cars, the successful one
    included). ``wall_seconds`` runs from the start of ``learn()`` (the first reset included) to
    that moment, PPO's updates included; building the environments and the model (numba's
    compilation among it) is ``setup_seconds``, apart. Without a success the run stops as soon
    as ``num_timesteps`` reaches ``--max-steps`` (a callback ends it mid-rollout, so the budget
    is kept to within ``n_envs - 1`` steps) and ``reached_goal`` is false. Extra keys beyond
    the ones asked for: ``steps_per_second``, ``setup_seconds`` and ``best_progress_fraction``
    (the best ``progress_fraction`` of any ended episode, a sign of how far a failed run got).

Choices
    - PPO keeps all of SB3's defaults (learning rate 3e-4, n_steps 2048, batch 64, 10 epochs,
      gamma 0.99, GAE 0.95, clip 0.2, no entropy bonus): the environment's reward (progress over
      the track's total, summing to 1 over a successful episode, -1 on a crash) is already of
      order one, so nothing calls for normalising it or for tuning, and "PPO out of the box" is
      the comparison this script is for. ``device="cpu"``.
    - The environment is the one asked for, with ``sensor.backend=batched`` (the faster ray
      caster) and any ``--set`` overrides after it.
    - SB3 gets its own ``DummyVecEnv`` over ``--n-envs`` (default 8) ``gymnasium.make``
      environments, not the native ``gymnasium.make_vec(..., "vector_entry_point")`` one. SB3's
      VecEnv API resets a finished environment within the same step and puts the last
      observation in ``info["terminal_observation"]``; the native env autoresets at the next
      step (the step after an end returns the reset observation with reward 0 and ignores the
      action). Adapting it would either feed PPO one spurious transition per episode or reach
      into the env's private restart machinery. What it could save is bounded: on map6 with 8
      cars (40 k steps, one thread) the DummyVecEnv's steps took 5.2 s of 16 s, PPO's updates
      8.7 s and the policy's forward passes the rest, so about 2.5 k steps/s overall against
      about 10 k steps/s for one car alone.
    - Seeds: ``PPO(seed=s)`` seeds Python, numpy, torch and the action space, and calls the
      VecEnv's ``seed(s)``, so car i's first ``reset`` gets seed ``s + i``; its later resets go
      on with that environment's own generator. A run is reproducible (same seed, same
      numbers, on the same machine and versions), ``wall_seconds`` aside.
    - ``torch.set_num_threads(1)`` (``--torch-threads``): the policy is a 64x64 MLP trained on
      minibatches of 64, too small for threads to pay, and on a small machine extra threads
      compete with the simulation. Not measured against more threads.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass

DEFAULT_TRACKS = ("map1", "map3", "map6")
BASE_OVERRIDES = ("sensor.backend=batched",)


def positive_int(text: str) -> int:
    try:
        value = int(text.replace("_", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def seed_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 0 <= value < 2**31:
        raise argparse.ArgumentTypeError(f"expected a seed in [0, 2**31), got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ppo_first_goal.py",
        description="Train SB3 PPO on symnav/Track-v0 until the first episode reaches the goal; "
        "one JSON line per (track, seed) on stdout, a markdown table on stderr.",
    )
    parser.add_argument(
        "--tracks",
        nargs="+",
        default=list(DEFAULT_TRACKS),
        metavar="TRACK",
        help="built-in track names or track files (default: %(default)s)",
    )
    parser.add_argument(
        "--seeds",
        nargs="+",
        type=seed_int,
        default=[0],
        metavar="SEED",
        help="seeds, one run each per track (default: %(default)s)",
    )
    parser.add_argument(
        "--max-steps",
        type=positive_int,
        default=1_000_000,
        help="step budget of a run, all environments together (default: %(default)s)",
    )
    parser.add_argument(
        "--n-envs",
        type=positive_int,
        default=8,
        help="environments in SB3's DummyVecEnv (default: %(default)s)",
    )
    parser.add_argument(
        "--torch-threads",
        type=positive_int,
        default=1,
        help="torch.set_num_threads (default: %(default)s)",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        dest="overrides",
        help="a config override for the environment, after sensor.backend=batched (repeatable)",
    )
    parser.add_argument(
        "--table",
        action="store_true",
        help="print the markdown table on stdout after the JSON lines instead of on stderr",
    )
    parser.add_argument(
        "--quiet", action="store_true", help="no progress line on stderr after each rollout"
    )
    parser.add_argument(
        "--summary",
        nargs="+",
        metavar="JSONL",
        help="train nothing: print the per-track medians of the JSON lines in these files",
    )
    _add_held_out(parser.add_argument_group("PPO against a GA driver on held-out tracks"))
    return parser


def _add_held_out(compare: argparse._ArgumentGroup) -> None:
    """The options of --held-out: PPO against a GA driver on held-out tracks."""
    compare.add_argument(
        "--held-out",
        metavar="SET",
        help="instead of first goals: train PPO on --train-tracks for --max-steps, then drive "
        "it and --ga on every track of SET (as symnav evaluate --tracks SET)",
    )
    compare.add_argument(
        "--ga", metavar="RUN", help="a GA run folder: its best.yaml, its config.yaml's rules"
    )
    compare.add_argument(
        "--train-tracks",
        metavar="SET",
        help="PPO's training set (default: the GA run's own, else generated:200)",
    )
    compare.add_argument(
        "--noise-seeds", type=positive_int, default=1, help="noise draws a held-out track"
    )
    compare.add_argument(
        "--eval-seed", type=seed_int, default=0, help="noise seed of the held-out drives"
    )
    compare.add_argument("--no-ppo", action="store_true", help="drive the GA alone (no SB3)")


@dataclass
class Outcome:
    reached_goal: bool
    env_steps: int
    episodes: int
    wall_seconds: float
    best_progress_fraction: float


def make_callback(max_steps: int, quiet: bool, label: str):
    from stable_baselines3.common.callbacks import BaseCallback

    class FirstGoal(BaseCallback):
        """Stops training at the first episode that ends with info["success"], or when
        num_timesteps reaches max_steps; records when."""

        def __init__(self):
            super().__init__()
            self.start = 0.0
            self.episodes = 0
            self.best = 0.0
            self.outcome: Outcome | None = None

        def _on_training_start(self) -> None:
            self.start = time.perf_counter()

        def _stop(self, reached: bool) -> bool:
            self.outcome = Outcome(
                reached_goal=reached,
                env_steps=int(self.num_timesteps),
                episodes=self.episodes,
                wall_seconds=time.perf_counter() - self.start,
                best_progress_fraction=self.best,
            )
            return False

        def _on_step(self) -> bool:
            reached = False
            for done, info in zip(self.locals["dones"], self.locals["infos"]):
                if done:
                    self.episodes += 1
                    self.best = max(self.best, float(info.get("progress_fraction", 0.0)))
                    reached = reached or bool(info.get("success", False))
            if reached:
                return self._stop(True)
            if self.num_timesteps >= max_steps:
                return self._stop(False)
            return True

        def _on_rollout_end(self) -> None:
            if quiet:
                return
            elapsed = time.perf_counter() - self.start
            rate = self.num_timesteps / elapsed if elapsed > 0 else 0.0
            print(
                f"{label}: {self.num_timesteps} steps, {self.episodes} episodes, "
                f"best progress {self.best:.3f}, {rate:.0f} steps/s",
                file=sys.stderr,
                flush=True,
            )

    return FirstGoal()


def make_env_fn(track: str, overrides: list[str]):
    import gymnasium

    import symnav.app.gym_env  # noqa: F401  (registers symnav/Track-v0)

    def make():
        return gymnasium.make("symnav/Track-v0", track=track, overrides=overrides)

    return make


def run(track: str, seed: int, args: argparse.Namespace, overrides: list[str]) -> dict:
    import stable_baselines3
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    setup_start = time.perf_counter()
    venv = DummyVecEnv([make_env_fn(track, overrides)] * args.n_envs)
    model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0)
    setup_seconds = time.perf_counter() - setup_start
    callback = make_callback(args.max_steps, args.quiet, f"{track} seed {seed}")
    try:
        # The callback stops at max_steps; the margin only keeps learn() from ending first.
        model.learn(total_timesteps=args.max_steps + args.n_envs, callback=callback)
    finally:
        venv.close()
    outcome = callback.outcome
    assert outcome is not None, "learn() ended without the callback stopping it"
    seconds = outcome.wall_seconds
    return {
        "track": track,
        "seed": seed,
        "reached_goal": outcome.reached_goal,
        "env_steps": outcome.env_steps,
        "episodes": outcome.episodes,
        "wall_seconds": round(seconds, 3),
        "max_steps": args.max_steps,
        "n_envs": args.n_envs,
        "sb3_version": stable_baselines3.__version__,
        "torch_version": torch.__version__,
        "steps_per_second": round(outcome.env_steps / seconds, 1) if seconds > 0 else None,
        "setup_seconds": round(setup_seconds, 3),
        "best_progress_fraction": round(outcome.best_progress_fraction, 4),
    }


def table(rows: list[dict]) -> str:
    lines = [
        "| track | seed | reached goal | env steps | episodes | wall s | steps/s |",
        "| --- | ---: | --- | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        steps = f"{r['env_steps']:,}" if r["reached_goal"] else f"> {r['env_steps']:,}"
        rate = "" if r["steps_per_second"] is None else f"{r['steps_per_second']:,.0f}"
        lines.append(
            f"| {r['track']} | {r['seed']} | {'yes' if r['reached_goal'] else 'no'} | {steps} "
            f"| {r['episodes']:,} | {r['wall_seconds']:.1f} | {rate} |"
        )
    return "\n".join(lines)


def summary(rows: list[dict]) -> str:
    """Per track: the seeds, how many reached the goal, and the median env steps and wall
    seconds to the first goal (n/a unless every seed reached it)."""
    import statistics

    lines = [
        "| track | seeds | reached goal | median env steps | median wall s |",
        "| --- | --- | ---: | ---: | ---: |",
    ]
    tracks = list(dict.fromkeys(r["track"] for r in rows))
    for track in tracks:
        runs = [r for r in rows if r["track"] == track]
        reached = [r for r in runs if r["reached_goal"]]
        every = len(reached) == len(runs)
        steps = f"{statistics.median(r['env_steps'] for r in runs):,.0f}" if every else "n/a"
        seconds = f"{statistics.median(r['wall_seconds'] for r in runs):.1f}" if every else "n/a"
        seeds = ", ".join(str(r["seed"]) for r in runs)
        lines.append(f"| {track} | {seeds} | {len(reached)}/{len(runs)} | {steps} | {seconds} |")
    return "\n".join(lines)


def read_rows(paths: list[str], parser: argparse.ArgumentParser) -> list[dict]:
    """The JSON lines (one run each) of `paths`; lines that are not JSON objects are skipped
    (the table a run prints after them)."""
    rows = []
    for path in paths:
        try:
            with open(path, encoding="utf-8") as fh:
                lines = fh.read().splitlines()
        except (OSError, UnicodeDecodeError) as error:
            parser.error(f"{path}: {error.strerror if isinstance(error, OSError) else error}")
        for line in lines:
            if line.startswith("{"):
                try:
                    row = json.loads(line)
                except json.JSONDecodeError as error:
                    parser.error(f"{path}: not a JSON line ({error})")
                keys = ("track", "seed", "reached_goal", "env_steps", "wall_seconds")
                if not isinstance(row, dict) or any(k not in row for k in keys):
                    parser.error(f"{path}: a line without {', '.join(keys)}: {line[:80]}")
                rows.append(row)
    if not rows:
        parser.error(f"no runs in {', '.join(paths)}")
    return rows


# ---------------------------------------------------------------- PPO and GA, held out


def ga_policy(best):
    """The best chromosome of a run as a policy of symnav/Track-v0: its network's forward pass
    on the observation; the action is the steering o1 - o2 the environment reads."""
    import numpy as np

    from symnav.agents.network import forward
    from symnav.app.replay.controller import load_controller

    controller = load_controller(best)
    weights = controller.setup.network.expand(controller.genes[None, :])
    odd = controller.setup.network.odd_inputs

    def policy(observation):
        inputs = np.asarray(observation, dtype=np.float64)[None, :]
        outputs = forward(weights, inputs, odd_inputs=odd)
        return float(outputs[0, 0] - outputs[0, 1])

    return policy


def ppo_policy(model):
    """A trained SB3 model as a policy: its deterministic action for the observation."""

    def policy(observation):
        return model.predict(observation, deterministic=True)[0]

    return policy


def default_train_tracks(config) -> str:
    """The set a GA run trained on, when it is one entry (or one track)."""
    names = list(config.track.names)
    if len(names) == 1:
        return names[0]
    return "generated:200" if names else config.track.name


def train_ppo_on(tracks: str, seed: int, args, config, overrides: list[str]):
    """PPO trained for --max-steps on `tracks` (a track drawn each episode)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from symnav.app.gym_env import TrackEnv

    def make():
        return TrackEnv(tracks=tracks, config=config, overrides=overrides)

    venv = DummyVecEnv([make] * args.n_envs)
    model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0)
    try:
        model.learn(total_timesteps=args.max_steps)
    finally:
        venv.close()
    return model


def compare(args, parser: argparse.ArgumentParser, overrides: list[str]) -> int:
    """--held-out: one JSON line per driver, the GA's first, then a table on stderr."""
    import numpy as np

    from symnav.app import api
    from symnav.app.replay.controller import best_yaml_path

    if args.ga is None:
        parser.error("--held-out needs --ga RUN, the GA run to compare with")
    if not args.no_ppo:
        try:
            import stable_baselines3  # noqa: F401
            import torch
        except ImportError as error:
            parser.error(f"{error.name} is not installed: pip install -e '.[rl]' (or --no-ppo)")
        torch.set_num_threads(args.torch_threads)
    try:
        best = best_yaml_path(args.ga)
        config_path = best.parent / "config.yaml"
        config = api.load_config(config_path)
        evaluate = {
            "noise_seeds": args.noise_seeds,
            "seed": args.eval_seed,
            "config": config_path,
            "overrides": overrides,
        }
        rows = [
            {"driver": "ga", "run": str(args.ga)}
            | api.evaluate_policy(
                ga_policy(best), args.held_out, observation_dtype=np.float64, **evaluate
            )
        ]
    except ValueError as error:  # SourceError, ParamError, a bad set: one line each
        parser.error(str(error))
    print(json.dumps(rows[0]), flush=True)
    if not args.no_ppo:
        train_tracks = args.train_tracks or default_train_tracks(config)
        for seed in args.seeds:
            model = train_ppo_on(train_tracks, seed, args, config_path, overrides)
            report = api.evaluate_policy(ppo_policy(model), args.held_out, **evaluate)
            row = {"driver": "ppo", "seed": seed, "train_tracks": train_tracks}
            row |= {"max_steps": args.max_steps} | report
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(held_out_table(rows), file=sys.stdout if args.table else sys.stderr, flush=True)
    return 0


def held_out_table(rows: list[dict]) -> str:
    lines = [
        "| driver | seed | tracks | success rate | mean progress |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        lines.append(
            f"| {r['driver']} | {r.get('seed', '')} | {r['tracks']} "
            f"| {100 * r['success_rate']:.1f} % | {100 * r['mean_progress_fraction']:.1f} % |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.summary:
        print(summary(read_rows(args.summary, parser)))
        return 0
    overrides = [*BASE_OVERRIDES, *args.overrides]
    if args.held_out is not None:
        return compare(args, parser, overrides)

    try:
        import stable_baselines3  # noqa: F401
        import torch
    except ImportError as error:
        parser.error(f"{error.name} is not installed: pip install -e '.[rl]'")
    torch.set_num_threads(args.torch_threads)

    # Build each track's environment once before any training, so that a bad track name or
    # override fails at once, in one line.
    for track in args.tracks:
        try:
            make_env_fn(track, overrides)().close()
        except (ValueError, OSError) as error:
            parser.error(str(error).splitlines()[0] if str(error) else repr(error))

    rows = []
    for track in args.tracks:
        for seed in args.seeds:
            row = run(track, seed, args, overrides)
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(table(rows), file=sys.stdout if args.table else sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
