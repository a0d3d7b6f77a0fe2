"""A run's folder: a new one made and locked, a run started in it, or resumed after its checkpoint
with every file checked against the config before anything is written."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path

from symnav.agents.evaluate import BACKENDS
from symnav.app.runs import crash_report
from symnav.app.runs.checkpoint import (
    check_checkpoint,
    read_checkpoint,
)
from symnav.app.runs.history import (
    read_history,
)
from symnav.app.runs.provenance import track_sha256, track_text
from symnav.app.runs.run_folder import (
    CHECKPOINT,
    CONFIG,
    HISTORY,
    LOCK_NAME,
    TRACK_COPY,
)
from symnav.app.runs.run_lock import RunLock, RunLockError
from symnav.app.setup.build import load_track
from symnav.app.setup.config import (
    MAX_CONFIG_BYTES,
    ConfigError,
    Override,
    as_override,
    dumps_config,
    load_run_config,
    run_config_from_text,
    vehicle_params,
)
from symnav.app.setup.sections import SECTIONS, Config
from symnav.app.training.reporter import Reporter
from symnav.app.training.train import Trainer, TrainingError
from symnav.tracks import builtin, track_file
from symnav.tracks.infra.atomic_file import (
    leftover_temporaries,
    write_text_atomic,
)
from symnav.tracks.infra.located_yaml import SourceError
from symnav.tracks.infra.source_file import read_text
from symnav.tracks.model import Track

RESUMABLE = {
    "run.generations",
    "run.workers",
    "run.record",
    "run.record_every",
    "run.stop_on_success",
    "run.car_tick_budget",
}


RUN_CONFIG_HEADER = "# the resolved config of this run folder, written by symnav train\n"
"""The first line of a run's config.yaml: what tells a run folder from a folder that merely
holds a config.yaml (which --resume must never overwrite)."""


def run_track(config: Config, folder: Path, say=None) -> Track:
    """The track a run folder trained on: its copy `track.yaml` (`say(note)` is told when the
    track its config names has changed since), or, in a folder older than copies, the one
    its config names."""
    vehicle = vehicle_params(config)
    copy = folder / TRACK_COPY
    if not os.path.lexists(copy):  # (a FIFO or folder there is refused by the loader)
        return load_track(config.track.name, vehicle)
    track = track_file.load(copy, vehicle.footprint)
    if say is not None:
        try:
            named = load_track(config.track.name, vehicle)
        except SourceError:
            named = None
        if named is None or track_sha256(named) != track_sha256(track):
            what = "cannot be read" if named is None else "has changed since the run began"
            say(f"{config.track.name} {what}; using the run's own copy {copy}")
    return track


def lock_run_folder(folder: Path) -> RunLock:
    """The run folder's lock, taken (TrainingError when another process holds it; OSError
    when the file system refuses locks)."""
    try:
        return RunLock(folder).acquire()
    except RunLockError as exc:
        if exc.machine:  # exit 1, not 2: the user's input is fine
            raise OSError(str(exc)) from None
        raise TrainingError(str(exc)) from None


def planned_folder(out: Path | None) -> Path:
    """The folder a new run will train in, not made yet: `out`, or the first name under runs/
    (the time, then -1, -2, ...) that no folder has."""
    if out is not None:
        return out
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    for n in range(1000):
        folder = Path("runs") / (stamp if n == 0 else f"{stamp}-{n}")
        if not os.path.lexists(folder):
            return folder
    raise TrainingError("cannot create a new folder under runs/")


def new_folder(out: Path) -> RunLock:
    """Make `out` a new, empty run folder, locked for this process (its lock is taken before
    anything is written, so two runs never share a folder)."""
    if out.exists() and not out.is_dir():
        raise TrainingError(f"{out} is a file, not a folder; give a new folder's name")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):  # a parent is a file
        raise TrainingError(f"cannot make {out}: a parent is not a folder") from None
    lock = lock_run_folder(out)
    if any(p.name != LOCK_NAME for p in out.iterdir()):
        lock.release()
        raise TrainingError(f"{out} exists and is not empty; use --resume {out} to continue it")
    return lock


def _absolute(name: str) -> str:
    """`name` made absolute when it is a path; a built-in, a generated set, a shipped set, or
    a bare name that names nothing here (so that its error says no built-in has that name)
    stays as given."""
    if builtin.is_builtin(name) or name.startswith("generated:"):
        return name
    if not builtin.looks_like_path(name) and not os.path.lexists(name):
        return name  # a shipped set (`hand`), or nothing: the loader says which
    return str(Path(name).resolve())


def with_absolute_track(config: Config) -> Config:
    """Tracks given as paths (files, folders, lists) are stored absolute, so the run resumes
    from anywhere."""
    section = dataclasses.replace(
        config.track,
        name=_absolute(config.track.name),
        names=tuple(_absolute(n) for n in config.track.names),
    )
    return dataclasses.replace(config, track=section)


def start_run(trainer: Trainer) -> int:
    """Write the resolved config and the track's copy into the trainer's new run folder and
    train from generation 1."""
    folder = trainer.folder
    config = trainer.config
    crash_report.set_run_folder(folder)
    write_text_atomic(folder / TRACK_COPY, track_text(trainer.track))
    write_text_atomic(folder / CONFIG, RUN_CONFIG_HEADER + dumps_config(config))
    tracks = trainer.tracks
    on = tracks[0].name if len(tracks) == 1 else f"{len(tracks)} tracks ({tracks[0].name}, ...)"
    trainer.reporter.line(
        f"training {config.network.kind} network {list(trainer.setup.network.layers)} "
        f"({trainer.setup.network.n_genes} genes) on {on}, population "
        f"{config.ga.population}, seed {config.run.seed} -> {folder}"
    )
    return trainer.run(None, [])


def continue_run(trainer: Trainer) -> int:
    """Resume the run in `trainer.folder` after its checkpoint; with none yet (stopped during
    generation 1), start it again from generation 1. Every file is checked against the
    config before anything is written; a mismatch is a TrainingError and changes nothing."""
    folder = trainer.folder
    crash_report.set_run_folder(folder)
    if not os.path.lexists(folder / CHECKPOINT):  # (a folder or FIFO there: refused)
        held = read_history(folder / HISTORY) if os.path.lexists(folder / HISTORY) else []
        if len(held) > 1:  # (history.csv is written just before the checkpoint: one may lead)
            raise TrainingError(
                f"{folder / CHECKPOINT}: missing, but {folder / HISTORY} holds generations "
                f"1..{len(held)}; the run cannot continue without losing them"
            )
        trainer.reporter.line(f"{folder} has no checkpoint yet: starting from generation 1")
        return start_run(trainer)
    checkpoint = read_checkpoint(folder)
    check_checkpoint(
        checkpoint,
        trainer.config.ga.population,
        trainer.setup.network.n_genes,
        folder / CHECKPOINT,
    )
    if checkpoint.seed_entropy != trainer.config.run.seed:
        raise TrainingError(
            f"{folder}: its checkpoint was made with seed {checkpoint.seed_entropy}"
            f", its config.yaml says run.seed {trainer.config.run.seed}"
        )
    if checkpoint.config_text is not None:
        _check_unchanged(folder, checkpoint.config_text, trainer.config)
    sha = trainer.tracks_sha256
    if checkpoint.track_sha256 is not None and checkpoint.track_sha256 != sha:
        what = (
            f"{trainer.track.name} is"
            if trainer.training_set is None
            else f"the set {', '.join(trainer.config.track.names)} is"
        )
        raise TrainingError(
            f"{folder}: the track has changed since the checkpoint (its sha256 was "
            f"{checkpoint.track_sha256[:12]}..., {what} now {sha[:12]}...)"
        )
    rows = read_history(folder / HISTORY)
    # history.csv is written just before the checkpoint: it may hold one generation more.
    history = [r for r in rows if r.generation <= checkpoint.generation]
    if len(history) != checkpoint.generation:
        held = f"generations 1..{len(history)}" if history else "no generation"
        raise TrainingError(
            f"{folder / HISTORY}: holds {held}, the checkpoint is at generation "
            f"{checkpoint.generation}; the history cannot be continued"
        )
    trainer.reporter.line(f"resuming {folder} after generation {checkpoint.generation}")
    return trainer.run(checkpoint, history)


def _check_unchanged(folder: Path, saved_text: str, config: Config) -> None:
    """Refuse a config.yaml whose non-resumable values differ from the checkpoint's."""
    try:
        saved = run_config_from_text(saved_text, f"{folder / CHECKPOINT} (its config)")
    except ConfigError as exc:  # an older symnav's config, no longer valid: nothing to compare
        raise TrainingError(
            f"{folder}: the checkpoint's own config cannot be read ({exc})"
        ) from None
    changed = []
    for section in SECTIONS:
        for f in dataclasses.fields(getattr(config, section)):
            key = f"{section}.{f.name}"
            old, new = (
                getattr(getattr(saved, section), f.name),
                getattr(getattr(config, section), f.name),
            )
            if key not in RESUMABLE and old != new:
                changed.append(f"{key} was {old!r}, is now {new!r}")
    if changed:
        raise TrainingError(
            f"{folder / CONFIG} has changed since the checkpoint: {'; '.join(changed)} "
            f"(only {', '.join(sorted(RESUMABLE))} may change on --resume)"
        )


def train_new(
    config: Config,
    track: Track | None,
    out: Path | None,
    reporter: Reporter,
    backend: str = "local",
    address: str | None = None,
) -> tuple[int, Path]:
    """Train `config` on `track` (None: the config's track or training set) in a new run folder
    (`out`, or a fresh one under runs/); returns (exit status, folder): 0 done, 130
    interrupted, 1 recording failed."""
    config = with_absolute_track(config)
    if backend not in BACKENDS:
        raise TrainingError(f"backend must be one of {', '.join(BACKENDS)} (got {backend!r})")
    # Building the trainer validates the set-up before its folder is made.
    folder = planned_folder(out)
    trainer = Trainer(config, track, folder, reporter, backend, address)
    lock = new_folder(folder)
    try:
        return start_run(trainer), folder
    finally:
        lock.release()
        crash_report.set_run_folder(None)


def resume(
    folder: Path,
    overrides: Sequence[str | Override],
    reporter: Reporter,
    backend: str = "local",
    address: str | None = None,
) -> int:
    """Continue the run in `folder`; `overrides` may change only the RESUMABLE keys.

    The folder is locked first; temporary files a killed process left are removed; a folder
    that is not a run (no checkpoint and a config.yaml symnav train did not write) is refused
    and left as it was."""
    for item in overrides:
        change = as_override(item)
        key = f"{change.section}.{change.key}"
        if key not in RESUMABLE:
            raise TrainingError(
                f"{key} cannot change on --resume (only {', '.join(sorted(RESUMABLE))})"
            )
    if not folder.is_dir():
        raise TrainingError(f"{folder} is not a folder, so it holds no run to resume")
    config_path = folder / CONFIG
    if not os.path.lexists(config_path):
        raise TrainingError(f"{folder} holds no run to resume (no config.yaml)")
    lock = lock_run_folder(folder)
    try:
        if not os.path.lexists(folder / CHECKPOINT) and not _written_by_train(config_path):
            raise TrainingError(
                f"{folder} holds no symnav run to resume: no checkpoint.npz, and its "
                "config.yaml was not written by symnav train (start a run with --config "
                f"{config_path} --out NEW_FOLDER)"
            )
        for leftover in leftover_temporaries(folder):
            leftover.unlink(missing_ok=True)
            reporter.line(f"removed {leftover.name}, left by a process that was stopped")
        config = load_run_config(config_path, overrides)
        # A set is loaded from its config (checked against the checkpoint's sha256).
        track = None if config.track.names else run_track(config, folder, reporter.line)
        return continue_run(Trainer(config, track, folder, reporter, backend, address))
    finally:
        lock.release()
        crash_report.set_run_folder(None)


def _written_by_train(config_path: Path) -> bool:
    """Whether symnav train wrote this config.yaml (ConfigError for one that is no file)."""
    return read_text(config_path, MAX_CONFIG_BYTES, ConfigError).startswith(RUN_CONFIG_HEADER)
