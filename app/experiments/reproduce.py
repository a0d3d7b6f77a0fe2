"""`symnav reproduce`: every run of a suite, in parallel over runs, then the report.

Runs are independent, so the suite parallelises over runs, not inside them: `jobs` runs at
once, each with one worker (a process pool here, or one Ray task a run). Each run lives in its
own folder under the output folder; running the same command again reuses finished runs and
continues unfinished ones from their checkpoints. Ctrl-C, SIGTERM or SIGHUP stop the suite:
the runs in flight are killed and lose at most the generation they were evaluating (every
generation is checkpointed atomically), and the next `symnav reproduce` continues them.

The output folder holds `suite.yaml` (a copy of the suite, what `symnav report` reads),
`reproduce.json` (how long each run took, on what), `runs/…` and the report.
"""

from __future__ import annotations

import contextlib
import json
import platform
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import asdict, dataclass
from pathlib import Path

from symnav.agents.evaluate import (
    BACKENDS,
    default_workers,
    detached_pool,
    kill_pool,
    stop_signals_held,
)
from symnav.app.experiments.suite import RunSpec, Suite
from symnav.app.runs.run_folder import BEST, CHECKPOINT, HISTORY
from symnav.tracks.infra import signals
from symnav.tracks.infra.atomic_file import write_text_atomic
from symnav.tracks.infra.located_yaml import SourceError

EVALUATION = "evaluation.json"
"""A run folder's evaluation of its best on the experiment's `evaluate` tracks."""
NOISE_CHECK = "noise_check.json"
"""A noisy run's success driven again on CHECK_DRAWS noise seeds it never saw."""
CHECK_DRAWS = 20  # [draws] the noise check's: evaluation seeds (k,), apart from training's
CHECK_RATE = 0.7  # [1] the share of them a noisy success must bring to the goal


@dataclass(frozen=True)
class RunResult:
    """How one run of the suite went."""

    folder: str
    status: int  # 0 done; otherwise symnav's exit status (2 bad input, 1 machine, ...)
    seconds: float  # [s] wall time of this call (training, and evaluation when asked)
    message: str = ""  # one line when it failed


def _evaluate(folder: Path, tracks: tuple[str, ...]) -> None:
    """Drive the run's best on every entry of `tracks` into its evaluation.json."""
    from symnav.app.replay.evaluation import evaluate_on

    result = {entry: evaluate_on(folder, entry) for entry in tracks}
    write_text_atomic(folder / EVALUATION, json.dumps(result, indent=1) + "\n")


def noise_check(folder: Path, tracks: tuple[str, ...], seed: int) -> dict:
    """A noisy success driven again: the best of `folder` on each of its training `tracks`
    with CHECK_DRAWS evaluation noise seeds of the run's `seed` (spawn keys (k,), which no
    training or confirmation draw has); {"draws", "rate" (the share of drives that reached
    the goal), "needed", "holds"}."""
    from symnav.app.replay.evaluation import evaluate_on

    drives = [evaluate_on(folder, entry, noise_seeds=CHECK_DRAWS, seed=seed) for entry in tracks]
    goals = sum(sum(row["success"] for row in d["per_track"]) for d in drives)
    count = sum(len(d["per_track"]) for d in drives)
    rate = goals / count
    return {"draws": CHECK_DRAWS, "rate": rate, "needed": CHECK_RATE, "holds": rate >= CHECK_RATE}


def train_one(out: str, spec: RunSpec, evaluate: tuple[str, ...] = ()) -> RunResult:
    """Train (or continue) one run of a suite in `out / spec.folder`, then evaluate its best
    (and check a noisy success on fresh noise seeds)."""
    from symnav.app.setup.config import sensor_spec
    from symnav.app.training.compare import first_success, run_or_continue
    from symnav.app.training.folders import with_absolute_track
    from symnav.app.training.reporter import Reporter
    from symnav.app.training.train import TrainingError

    started = time.perf_counter()
    folder = Path(out) / spec.folder
    try:
        config = with_absolute_track(spec.load())
        status = run_or_continue(config, folder, Reporter(quiet=True))
        if status == 0 and evaluate and (folder / BEST).is_file():
            if not (folder / EVALUATION).is_file():
                _evaluate(folder, evaluate)
        noisy = not sensor_spec(config, 1.0).noise_free  # (noise does not depend on the lane)
        if status == 0 and noisy and not (folder / NOISE_CHECK).is_file():
            if first_success(folder) is not None:
                tracks = config.track.names or (config.track.name,)
                check = noise_check(folder, tracks, config.run.seed)
                write_text_atomic(folder / NOISE_CHECK, json.dumps(check, indent=1) + "\n")
    except (TrainingError, SourceError, ValueError) as exc:  # ParamError and TrackSetError too
        return RunResult(spec.folder, 2, time.perf_counter() - started, _one_line(exc))
    except OSError as exc:
        return RunResult(spec.folder, 1, time.perf_counter() - started, _one_line(exc))
    return RunResult(spec.folder, status, time.perf_counter() - started)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


class _Progress:
    """One line a finished run and an overall bar with the time left (rich, on stderr)."""

    def __init__(self, total: int, quiet: bool):
        self.quiet = quiet
        if quiet:
            return
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

        console = Console(stderr=True, highlight=False, soft_wrap=True)
        self.bar = Progress(
            "[progress.description]{task.description}",
            BarColumn(),
            MofNCompleteColumn(),
            TimeRemainingColumn(),
            console=console,
            transient=True,
        )
        self.task = self.bar.add_task("runs", total=total)
        self.bar.start()

    def done(self, result: RunResult, out: Path) -> None:
        if self.quiet:
            return
        self.bar.console.print(_describe(result, out))
        self.bar.advance(self.task)

    def close(self) -> None:
        if not self.quiet:
            self.bar.stop()


def _describe(result: RunResult, out: Path) -> str:
    from symnav.app.runs.history import read_history
    from symnav.app.runs.run_folder import RunFileError
    from symnav.app.training.compare import first_success

    if result.status >= 128:
        if (out / result.folder / CHECKPOINT).exists():
            return f"{result.folder}: stopped; its last checkpoint is kept"
        return f"{result.folder}: stopped before its first checkpoint"
    if result.status != 0:
        return f"{result.folder}: failed (status {result.status}): {result.message}"
    folder = out / result.folder
    try:
        found = first_success(folder)
        ran = len(read_history(folder / HISTORY))
    except RunFileError as exc:
        return f"{result.folder}: {exc}"
    what = f"success at generation {found}" if found else f"no success in {ran} generations"
    return f"{result.folder}: {what} ({result.seconds:.1f} s)"


def reproduce(
    suite: Suite,
    out: Path,
    *,
    jobs: int = 0,
    backend: str = "local",
    address: str | None = None,
    quiet: bool = False,
    source_text: str | None = None,
    command: str | None = None,
    readings: str = "all",
) -> tuple[int, list[RunResult]]:
    """Run every run of `suite` into `out` (reusing finished ones); returns (exit status,
    results). `source_text`: the suite's YAML as run (default: its file), kept as
    out/suite.yaml. The report is written by the caller (app/experiments/report.py)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)} (got {backend!r})")
    out.mkdir(parents=True, exist_ok=True)
    if source_text is None:
        source_text = Path(suite.source).read_text(encoding="utf-8")
    write_text_atomic(out / "suite.yaml", source_text)
    suite = suite.with_readings(readings)
    specs = suite.runs()
    evaluate = {e.id: e.evaluate for e in suite.experiments}
    jobs = max(1, min(jobs or default_workers(), len(specs)))
    started = time.perf_counter()
    progress = _Progress(len(specs), quiet)
    results: list[RunResult] = []
    status = 0
    kept = "the finished runs and the others' last checkpoints are kept"
    try:
        run = _run_ray if backend == "ray" else _run_local
        with signals.keeping_while(kept):
            for result in run(str(out), specs, evaluate, jobs, address):
                results.append(result)
                progress.done(result, out)
                if result.status >= 128:  # one job, in this process: its checkpoint is kept
                    status = result.status
                    break
    except KeyboardInterrupt as exc:
        status = signals.exit_status(exc)
    finally:
        progress.close()
    wall = time.perf_counter() - started
    _write_timings(out, suite, results, wall, jobs, backend, command, readings)
    if status:
        done = sum(r.status == 0 for r in results)
        print(
            f"symnav reproduce: stopped after {done} of {len(specs)} runs; the same command "
            "continues the others",
            file=sys.stderr,
        )
        return status, results
    return (0 if all(r.status == 0 for r in results) else 1), results


def _run_local(out: str, specs: list[RunSpec], evaluate: dict, jobs: int, address):
    """Yield each run's result as it finishes, `jobs` runs at once in spawned processes."""
    if jobs == 1:
        for spec in specs:
            yield train_one(out, spec, evaluate[spec.experiment])
        return
    pool = detached_pool(jobs)
    try:
        pending: set[Future] = set()
        queue = list(specs)
        while queue or pending:
            while queue and len(pending) < jobs:
                spec = queue.pop(0)
                with stop_signals_held():
                    pending.add(pool.submit(train_one, out, spec, evaluate[spec.experiment]))
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                yield future.result()
    except BaseException:
        kill_pool(pool)  # (the runs keep their checkpoints)
        raise
    pool.shutdown(wait=True)


def _run_ray(out: str, specs: list[RunSpec], evaluate: dict, jobs: int, address: str | None):
    """Yield each run's result as it finishes, one Ray task a run."""
    try:
        import ray
    except ImportError:
        raise RuntimeError("the ray backend needs Ray: pip install 'symnav[ray]'") from None
    started_here = not ray.is_initialized()
    if started_here:
        options = {"num_cpus": jobs} if address is None else {"address": address}
        ray.init(include_dashboard=False, log_to_driver=False, **options)
    task = ray.remote(num_cpus=1)(train_one)
    refs = {task.remote(out, s, evaluate[s.experiment]): s for s in specs}
    try:
        pending = list(refs)
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            yield ray.get(finished[0])
    except BaseException:
        for ref in refs:
            with contextlib.suppress(ray.exceptions.RayError):  # (one that already ended)
                ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:
            ray.shutdown()


def _write_timings(
    out: Path,
    suite: Suite,
    results: list[RunResult],
    wall: float,
    jobs: int,
    backend: str,
    command: str | None,
    readings: str = "all",
) -> None:
    """reproduce.json: the suite's wall time, each run's, the readings run (those of every
    call so far: their runs are on disk) and the machine (for the report)."""
    from symnav.app.runs.provenance import _version

    try:
        earlier = json.loads((out / "reproduce.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):  # none yet, or unreadable: this call's figures alone
        earlier = {}
    document = {
        "suite": suite.name,
        "command": command or earlier.get("command"),
        "readings": _readings_run(earlier.get("readings"), readings),
        "wall_seconds": wall + float(earlier.get("wall_seconds", 0.0)),
        "jobs": jobs,
        "backend": backend,
        "machine": {
            "cores": default_workers(),
            "backend": backend,
            "jobs": jobs,
            "symnav": _version("symnav"),
            "python": platform.python_version(),
            "numpy": _version("numpy"),
            "pymunk": _version("pymunk"),
            "numba": _version("numba"),
            "platform": platform.platform(),
        },
        "runs": [asdict(r) for r in _merged(out, results)],
    }
    write_text_atomic(out / "reproduce.json", json.dumps(document, indent=1) + "\n")


def _readings_run(earlier: object, now: str) -> str:
    """`all`, or the comma-separated readings of this call and the earlier ones."""
    if now == "all" or earlier == "all":
        return "all"
    before = earlier.split(",") if isinstance(earlier, str) and earlier else []
    return ",".join(dict.fromkeys([*before, *(r.strip() for r in now.split(","))]))


def _merged(out: Path, results: list[RunResult]) -> list[RunResult]:
    """This call's results, each run's seconds added to what earlier calls spent on it."""
    try:
        earlier = [
            RunResult(r["folder"], int(r["status"]), float(r["seconds"]), str(r["message"]))
            for r in json.loads((out / "reproduce.json").read_text(encoding="utf-8"))["runs"]
        ]
    except (OSError, ValueError, KeyError, TypeError):  # none yet, or unreadable
        earlier = []
    spent = {r.folder: r.seconds for r in earlier}
    now = [
        RunResult(r.folder, r.status, r.seconds + spent.get(r.folder, 0.0), r.message)
        for r in results
    ]
    done = {r.folder for r in now}
    return [r for r in earlier if r.folder not in done] + now
