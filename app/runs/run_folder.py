"""The layout of a run folder: every file's name, once, and the error its files raise.

Each file has its module: history.csv and per_track.csv app/runs/history.py, best.yaml
app/runs/best_file.py, the checkpoint app/runs/checkpoint.py, validation.csv
app/training/validation.py, the lock app/runs/run_lock.py (docs/run-folder.md).

Every file is written atomically, so a crash or Ctrl-C never leaves one half-written.
The checkpoint is `checkpoint.npz` (arrays) plus `checkpoint.yaml` (scalars), no pickle.

Every file is read back as input like any other: a file that is damaged, edited by hand or
not what its name says raises one `RunFileError` whose one line names the file, the line and
field where there is one, what is wrong and what was given.
"""

from __future__ import annotations

from symnav.tracks.infra.located_yaml import SourceError

CONFIG = "config.yaml"  # the resolved config
HISTORY = "history.csv"  # one row a generation
PER_TRACK = "per_track.csv"  # one row a generation and training track
BEST = "best.yaml"  # the driver
CHECKPOINT = "checkpoint.npz"  # the arrays of the last finished generation
CHECKPOINT_META = "checkpoint.yaml"  # its scalars
TRACK_COPY = "track.yaml"  # the track the run trained on (the first of its last draw)
VALIDATION = "validation.csv"  # with track.validation: each generation's best on it
FAILED_CHROMOSOMES = "failed_chromosomes.npz"  # what an evaluation that failed was given
LOCK_NAME = ".symnav.lock"  # held while a process writes the folder
BEST_FILM = "best.mp4"
PROGRESS_FILM = "progress.mp4"  # with run.record_every
FITNESS_PLOT = "fitness.png"
TRAJECTORY_PLOT = "trajectory.png"
STEERING_PLOT = "steering.png"
HELD_OUT_PLOT = "held_out.png"  # symnav plot --tracks


class RunFileError(SourceError):
    """A run folder's file that cannot be used: `FILE:LINE:COLUMN: field: what is wrong (got
    ...)`, or `FILE: field: ...` / `FILE: ...` where the file has no lines (the checkpoint) or
    the problem no field."""
