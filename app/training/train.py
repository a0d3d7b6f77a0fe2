"""Training: the generation loop and its run folder (behind `symnav train` and `api.train`).

A run trains on one track (`track.name`) or on a set (`track.names`, app/setup/track_sets.py): every
chromosome drives every track of the set, its fitness combines them (agents/set_fitness.py),
and it succeeds when it reaches every goal. best.mp4 films the first track of the set.

Randomness: one root `SeedSequence(run.seed)`, its streams named in agents/seeding.py. A
generation's result depends only on the seed, the config and the population, never on the
worker count, and a resumed run continues exactly where it stopped.
"""

from __future__ import annotations

import io
import os
import threading
import time
from pathlib import Path

import numpy as np

from symnav.agents.episode import Setup, progress_measure
from symnav.agents.evaluate import EvaluationError, SerialEvaluator, default_workers
from symnav.agents.ga import best_index, sanitize_fitness
from symnav.agents.hybrid_evaluator import make_evaluator
from symnav.agents.optimizer import State
from symnav.agents.seeding import confirmation_seeds, ga_rng, individual_seeds, noise_seed
from symnav.agents.set_fitness import SetOutcome, combine
from symnav.agents.success import Confirmation
from symnav.app.replay.controller import Controller
from symnav.app.runs.best_file import write_best
from symnav.app.runs.checkpoint import (
    Checkpoint,
    Leaders,
    kept_clause,
    read_checkpoint,
    write_checkpoint,
)
from symnav.app.runs.history import (
    HistoryRow,
    PerTrackRow,
    car_ticks_spent,
    first_success,
    per_track_rows,
    read_per_track,
    summarise,
    write_history,
    write_per_track,
)
from symnav.app.runs.provenance import provenance, set_sha256, track_sha256, track_text
from symnav.app.runs.run_folder import (
    BEST,
    CHECKPOINT,
    FAILED_CHROMOSOMES,
    HISTORY,
    PER_TRACK,
    TRACK_COPY,
    RunFileError,
)
from symnav.app.setup.build import build_setup, load_track
from symnav.app.setup.config import (
    dumps_config,
    optimizer_of,
    success_rule,
    training_set_of,
    validation_set_of,
    vehicle_params,
)
from symnav.app.setup.sections import Config, RunSection
from symnav.app.setup.track_sets import TrackSetError, TrainingSet
from symnav.app.training import run_end, validation
from symnav.app.training.reporter import Reporter, say_always
from symnav.tracks.infra import signals
from symnav.tracks.infra.atomic_file import (
    write_bytes_atomic,
    write_text_atomic,
)
from symnav.tracks.infra.located_yaml import SourceError
from symnav.tracks.model import ParamError, Track

"""Each training track's best progress per generation (app/runs/run_folder.py, PerTrackRow)."""


class TrainingError(ValueError):
    """A run cannot start or continue; printed without a traceback."""


def run_finished(run: RunSection, history: list[HistoryRow]) -> bool:
    """True when the run's last generation (history[-1]) ends it: the generation limit, the
    first success with stop_on_success, or the car-tick budget spent."""
    last = history[-1]
    return (
        last.generation >= run.generations
        or (run.stop_on_success and last.success)
        or _budget_spent(run, history)
    )


def _budget_spent(run: RunSection, history: list[HistoryRow]) -> bool:
    return 0 < run.car_tick_budget <= car_ticks_spent(history)


def _config_track(config: Config, vehicle) -> Track:
    """The track `config.track.name` names; a name that names no track file is a TrainingError
    naming the key, as track.names' are (a file's own error names the file and its line)."""
    try:
        return load_track(config.track.name, vehicle)
    except SourceError as exc:
        if exc.line > 0:  # a problem at a line of the file: FILE:LINE names it
            raise
        raise TrainingError(f"track.name: {exc}") from None


def training_set(config: Config) -> TrainingSet | None:
    """The run's training set when its config names one (track.names), else None."""
    try:
        return training_set_of(config)
    except TrackSetError as exc:  # (the config's own checks ran the same rules)
        raise TrainingError(f"track.names: {exc.message}") from None


# Where a domain rule that depends on the track lives in the config.
_CONFIG_FIELD = {"progress_cell": "track.progress_cell", "max_range": "sensor.max_range"}


class Trainer:
    """Runs generations of one configured run inside its folder.

    `track` is the run's one track; None: the config's (its track.name, or its training set
    track.names, whose tracks are loaded here)."""

    def __init__(
        self,
        config: Config,
        track: Track | None,
        folder: Path,
        reporter: Reporter,
        backend: str = "local",
        address: str | None = None,
    ):
        self.config, self.folder, self.reporter = config, folder, reporter
        self.backend, self.address = backend, address
        self.training_set = training_set(config)
        self.validation = validation_set_of(config)
        vehicle = vehicle_params(config)
        if self.training_set is not None:
            tracks = self._load_set(0)
        else:
            tracks = [track if track is not None else _config_track(config, vehicle)]
        self.epoch = 0
        self.rule = success_rule(config)
        self.confirmation: Confirmation | None = None
        self._use(tracks)
        self.optimizer = optimizer_of(config)
        if self.optimizer.kind == "cmaes":
            from symnav.agents.cmaes import import_cma

            try:
                import_cma()
            except RuntimeError as exc:
                raise TrainingError(f"optimizer.kind=cmaes: {exc}") from None
        self.tracks_sha256 = set_sha256(tracks)
        self.provenance = provenance(self.track)
        self.config_text = dumps_config(config)  # what each checkpoint keeps, made once
        self.best_driver: Controller | None = None
        """best.yaml's driver as `load_controller` reads it back, for the run's end."""

    def _load_set(self, epoch: int) -> list[Track]:
        assert self.training_set is not None
        footprint = vehicle_params(self.config).footprint
        try:
            return self.training_set.tracks(epoch, footprint)
        except ValueError as exc:  # the generator found no valid layout
            raise TrainingError(f"track.names: {exc}") from None

    def _use(self, tracks: list[Track]) -> None:
        """Train on `tracks` from now on (their set-ups, totals and names)."""
        setups, totals = [], []
        for track in tracks:
            try:
                setup = build_setup(self.config, track)
                totals.append(progress_measure(setup.track, setup.episode)[1])
            except ParamError as exc:  # a rule that needs the track: the progress grid, range
                field_ = _CONFIG_FIELD.get(exc.name, exc.name)
                raise TrainingError(f"{field_}: {exc.message} (on track {track.name})") from None
            setups.append(setup)
        self.tracks, self.setups, self.totals = tracks, setups, totals
        self.track, self.setup, self.total = tracks[0], setups[0], totals[0]
        if not self.setup.sensor.noise_free and self.rule.noise_seeds:
            self.confirmation = Confirmation(setups, self.rule)

    def _success(self, generation: int, genes: np.ndarray, trained: bool) -> tuple[bool, float]:
        """(success, rate) of generation `generation` whose fittest chromosome is `genes` and
        reached every goal in training or not (`trained`): agents/success.py's rule."""
        if self.confirmation is None:
            return trained, float(trained)
        seeds = confirmation_seeds(self.config.run.seed, generation, self.rule.noise_seeds)
        rate = self.confirmation.rate(genes, seeds)
        return self.rule.confirms(rate), rate

    def _resample(self, generation: int, evaluator) -> None:
        """Draw the training set of `generation`'s epoch when it is a new one."""
        if self.training_set is None:
            return
        epoch = self.training_set.epoch(generation)
        if epoch != self.epoch:
            self._use(self._load_set(epoch))
            self.epoch = epoch
            self.provenance = {**self.provenance, "track_sha256": track_sha256(self.track)}
            evaluator.use(self.setups)
            names = ", ".join(t.name for t in self.tracks[:3])
            more = ", ..." if len(self.tracks) > 3 else ""
            self.reporter.line(f"generation {generation}: new training set ({names}{more})")

    def run(self, resume: Checkpoint | None, history: list[HistoryRow]) -> int:
        """Train from generation 1 (`resume` None) or after a checkpoint; returns an exit code.
        Meanwhile a hard stop's line names the last checkpoint written (`signals.keeping`)."""
        with signals.keeping_while(kept_clause(resume.generation if resume else 0)):
            return self._run(resume, history)

    def _run(self, resume: Checkpoint | None, history: list[HistoryRow]) -> int:
        cfg = self.config.run
        started = self._start(resume, history)
        if isinstance(started, int):  # a finished run: what its end had left undone, done
            return started
        state, leaders = started
        written = resume.generation if resume is not None else 0  # last checkpoint on disk
        per_track = self._per_track_kept(written, history)
        try:
            evaluator = make_evaluator(
                self.setups, self.config.ga.population, cfg.workers, self.backend, self.address
            )
        except RuntimeError as exc:
            raise TrainingError(str(exc)) from exc
        self._warming: threading.Thread | None = None
        try:
            while True:
                leaders, fitness = self._generation(state, evaluator, leaders, history, per_track)
                written = state.generation
                signals.raise_if_stopping()  # (a stop some library caught: after this checkpoint)
                self._start_warm_up(evaluator)
                if run_finished(cfg, history):
                    break
                state = self.optimizer.tell(state, fitness, ga_rng(cfg.seed, state.generation))
        except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM or SIGHUP (tracks/infra/signals.py)
            written = self._kept_generation(written)
            signals.keeping(kept_clause(written))  # (a stop just after a checkpoint's write)
            kept = f"checkpoint of generation {written} kept" if written else "no generation done"
            say_always(
                self.reporter,
                f"stopped by {getattr(exc, 'name', 'Ctrl-C')}: {kept}; continue with "
                f"symnav train --resume {self.folder}",
            )
            return signals.exit_status(exc)
        except EvaluationError as exc:
            raise self._evaluation_failed(exc) from exc
        finally:
            evaluator.close()
        return self._finish(leaders, history)

    def _start(
        self, resume: Checkpoint | None, history: list[HistoryRow]
    ) -> tuple[State, Leaders] | int:
        """The optimiser's state and the leaders to go on from: generation 1's, or the
        checkpoint's. A run that had finished gets what its end left undone (validation,
        the film) and its exit status instead."""
        cfg = self.config.run
        n_genes = self.setup.network.n_genes
        if resume is None:
            state = self.optimizer.initialize(ga_rng(cfg.seed, 0), n_genes)
            return state, Leaders(np.empty((0, n_genes)), np.empty(0), np.empty(0, dtype=np.int64))
        leaders = resume.leaders
        if resume.generation >= cfg.generations or (history and run_finished(cfg, history)):
            self.reporter.line(f"run already finished at generation {resume.generation}")
            chose = self._choose_final(leaders, history)  # (a signal cut it short)
            if chose is not None:
                return chose
            if self.recording_missing():  # a signal cut the recording short
                return self._record(leaders)
            return 0
        try:
            previous = self.optimizer.load(resume.generation, resume.population, resume.optimizer)
        except ValueError as exc:
            raise TrainingError(
                f"{self.folder / CHECKPOINT}: {exc} (optimizer.kind is {self.optimizer.kind})"
            ) from None
        return self.optimizer.tell(
            previous, resume.fitness, ga_rng(cfg.seed, resume.generation)
        ), leaders

    def _generation(
        self,
        state: State,
        evaluator,
        leaders: Leaders,
        history: list[HistoryRow],
        per_track: list[PerTrackRow],
    ) -> tuple[Leaders, np.ndarray]:
        """Evaluate generation `state.generation`, append its rows to `history` and
        `per_track`, write them, best.yaml (when it improved) and the checkpoint; returns the
        leaders with it and its fitness."""
        cfg, g = self.config.run, state.generation
        started = time.perf_counter()
        self._resample(g, evaluator)
        population = self.optimizer.ask(state)
        outcomes = evaluator.evaluate_tracks(
            population, individual_seeds(cfg.seed, g, len(population))
        )
        step = self.setup.vehicle.speed * self.setup.vehicle.dt
        outcome = combine(outcomes, self.totals, step, self.config.episode.aggregate)
        i = best_index(outcome.fitness)
        success, rate = self._success(g, population[i], bool(outcome.success[i]))
        row = summarise(g, outcome, time.perf_counter() - started, success, rate)
        history.append(row)
        per_track += per_track_rows(g, outcome, [t.name for t in self.tracks])
        improved = self._replaces_best(leaders, history, g, outcome.fitness[i])
        leaders = leaders.append(population[i], outcome.fitness[i], i)
        if improved:
            self._write_best(g, i, population[i], outcome, row)
        write_history(self.folder / HISTORY, history)
        write_per_track(self.folder / PER_TRACK, per_track)
        checkpoint = Checkpoint(
            g,
            population,
            outcome.fitness,
            leaders,
            cfg.seed,
            config_text=self.config_text,
            track_sha256=self.tracks_sha256,
            optimizer=self.optimizer.save(state),
        )
        write_checkpoint(self.folder, checkpoint, self.provenance)
        self.reporter.generation(row, cfg.generations)
        return leaders, outcome.fitness

    def _start_warm_up(self, evaluator) -> None:
        """With run.record, once: import the recording's code on a thread while other
        processes evaluate (never while this one does: the thread would take its time)."""
        if self.config.run.record and self._warming is None and evaluator.elsewhere:
            self._warming = threading.Thread(
                target=run_end.warm_up_recording, name="warm-up", daemon=True
            )
            self._warming.start()

    def _evaluation_failed(self, exc: EvaluationError) -> TrainingError:
        """The TrainingError of chromosomes that failed to evaluate, dumped to a file."""
        dump = self.folder / FAILED_CHROMOSOMES
        buffer = io.BytesIO()
        np.savez(buffer, indices=exc.indices, genes=exc.genes)
        write_bytes_atomic(dump, buffer.getvalue())
        return TrainingError(
            f"{exc}; their chromosomes are in {dump}; the checkpoint of the "
            "last finished generation is intact"
        )

    def _finish(self, leaders: Leaders, history: list[HistoryRow]) -> int:
        """The run's last line, then its final choice (validation), film and plots."""
        cfg = self.config.run
        success = first_success(history)
        best = leaders.best_generation
        self.reporter.line(
            f"done: {len(history)} generations, best fitness {leaders.best_fitness:.1f} "
            f"(generation {best}), "
            + (f"first success at generation {success}" if success else "no success")
            + (" (its car-tick budget spent)" if _budget_spent(cfg, history) else "")
            + f"; run folder {self.folder}"
        )
        chose = self._choose_final(leaders, history)
        if chose is not None:
            return chose
        if cfg.record:
            return self._record(leaders)
        return 0

    def _choose_final(self, leaders: Leaders, history: list[HistoryRow]) -> int | None:
        """With track.validation, once the run has ended: best.yaml becomes the generation
        whose best reaches the most validation goals (app/training/validation.py), then the
        film and plots are made of it. None when there is nothing to do (no validation set, or
        validation.csv already covers every generation), else the exit status."""
        if self.validation is None:
            return None
        done = validation.read_rows(self.folder)
        if done is not None and len(done) == len(leaders.fitness):
            return None
        loaders = self.validation.loaders()
        workers = self.config.run.workers or default_workers()
        self.reporter.line(
            f"validation: the best of each of {len(leaders.fitness)} generations drives "
            f"{len(loaders)} validation tracks ..."
        )

        def progress(t: int, n: int) -> None:
            if n >= 10 and t % max(1, n // 10) == 0 and t:
                self.reporter.line(f"  validation track {t + 1}/{n}")

        try:
            firsts: dict[int, Setup] = {}  # a draw's first track's set-up, built once a draw
            generations = range(1, len(leaders.fitness) + 1)
            candidates = [self._candidate(g, leaders, firsts) for g in generations]
            footprint = vehicle_params(self.config).footprint
            rows = validation.drive(candidates, self.validation, footprint, workers, progress)
            chosen = validation.pick(rows)
            self._write_chosen(chosen.generation, leaders, history)
            validation.write_rows(self.folder, rows)
        except KeyboardInterrupt as exc:
            say_always(
                self.reporter,
                f"validation stopped by {getattr(exc, 'name', 'Ctrl-C')}; the run is complete: "
                f"symnav train --resume {self.folder} chooses its final driver",
            )
            return signals.exit_status(exc)
        except ValueError as exc:  # a generated validation track without a layout
            raise TrainingError(f"track.validation: {exc}") from None
        ties = sum(r.driven == chosen.driven for r in rows)
        self.reporter.line(
            f"validation: generation {chosen.generation}'s best reached {chosen.driven} of "
            f"{chosen.tracks} goals, the most"
            + (f" ({ties} generations did; the latest wins)" if ties > 1 else "")
            + f"; best.yaml is generation {chosen.generation}"
        )
        if self.config.run.record:
            return self._record(leaders)
        return 0

    def _candidate(
        self, generation: int, leaders: Leaders, firsts: dict[int, Setup]
    ) -> validation.Candidate:
        """Generation `generation`'s best as best.yaml would hold it: the set-up of its first
        training track (`firsts`, by draw, fills as it goes), its genes, its training
        episode's noise seed."""
        epoch = self.training_set.epoch(generation) if self.training_set is not None else 0
        if epoch not in firsts:
            if self.training_set is None:
                first = self.track
            else:
                _, load = self.training_set.loaders(epoch)[0]
                first = load(vehicle_params(self.config).footprint)
            firsts[epoch] = build_setup(self.config, first)
        individual = int(leaders.individual[generation - 1])
        return validation.Candidate(
            generation,
            firsts[epoch],
            leaders.genes[generation - 1],
            noise_seed(self.config.run.seed, generation, individual),
        )

    def _write_chosen(self, generation: int, leaders: Leaders, history: list[HistoryRow]) -> None:
        """best.yaml (and track.yaml) of generation `generation`'s best, which drives its
        training tracks again, alone, with its training noise: the same facts as when that
        generation wrote it."""
        if self.training_set is not None:
            epoch = self.training_set.epoch(generation)
            if epoch != self.epoch:
                self._use(self._load_set(epoch))
                self.epoch = epoch
                self.provenance = {**self.provenance, "track_sha256": track_sha256(self.track)}
        individual = int(leaders.individual[generation - 1])
        genes = leaders.genes[generation - 1]
        seed = noise_seed(self.config.run.seed, generation, individual)
        outcomes = SerialEvaluator(self.setups, 1).evaluate_tracks(genes[None, :], [seed])
        step = self.setup.vehicle.speed * self.setup.vehicle.dt
        outcome = combine(outcomes, self.totals, step, self.config.episode.aggregate)
        row = history[generation - 1]
        self._write_best(generation, individual, genes, outcome, row, at=0)

    def _draw_start(self, generation: int) -> int:
        """The first generation of the draw `generation` trains on: 1, or on a set drawn
        afresh every K generations (fitness on another draw is another scale), the draw's."""
        if self.training_set is not None and self.training_set.resample_every:
            return self.training_set.epoch(generation) * self.training_set.resample_every + 1
        return 1

    def _replaces_best(
        self, leaders: Leaders, history: list[HistoryRow], generation: int, fitness: float
    ) -> bool:
        """Whether generation `generation`'s best (`fitness`, its row last in `history`)
        becomes best.yaml: a success replaces any best that did not succeed, and among
        successes, or while none has, the fitter wins (since the current draw began)."""
        first = self._draw_start(generation)
        row = history[generation - 1]
        earlier = leaders.fitness[first - 1 : generation - 1]
        succeeded = [r.best_fitness for r in history[first - 1 : generation - 1] if r.success]
        if succeeded:
            return row.success and max(succeeded) < fitness
        beats = not len(earlier) or float(sanitize_fitness(earlier).max()) < fitness
        return row.success or beats

    def _per_track_kept(self, generation: int, history: list[HistoryRow]) -> list[PerTrackRow]:
        """per_track.csv's rows up to `generation` (the checkpoint's), to continue; none in a
        folder older than per_track.csv (whose history.csv has no success_rate column either).
        TrainingError when the file is missing or ends before that generation: it is never
        rewritten with only the resumed generations."""
        path = self.folder / PER_TRACK  # (with resampling, its tracks change: not checked)
        if generation == 0:
            return []
        older = any(row.success_rate is None for row in history)  # an older symnav's folder
        if not os.path.lexists(path):
            if older:
                return []
            raise TrainingError(
                f"{path}: missing (it holds every generation's progress on each track); the "
                "run cannot continue without losing it"
            )
        names = None if self.config.track.resample_every else {t.name for t in self.tracks}
        kept = [r for r in read_per_track(path, names) if r.generation <= generation]
        if not older and (not kept or kept[-1].generation < generation):
            last = kept[-1].generation if kept else 0
            raise TrainingError(
                f"{path}: ends at generation {last}, before the checkpoint's {generation}; the "
                "run cannot continue without losing the generations between"
            )
        return kept

    def _write_best(
        self,
        g: int,
        i: int,
        genes: np.ndarray,
        outcome: SetOutcome,
        row: HistoryRow,
        at: int | None = None,
    ) -> None:
        """best.yaml: the chromosome and how it drove (its training episode), with its
        generation's success and success rate (`row`'s, agents/success.py's rule). Its track is
        the set's first; on a set it also lists every track's result. The run's track.yaml is
        that track. `at` is the chromosome's row in `outcome` (default: `i`)."""
        first = outcome.tracks[0]
        i, k = (i, i) if at is None else (i, at)
        facts: dict = {"generation": g, "individual": i, "fitness": float(outcome.fitness[k])}
        if len(outcome.tracks) == 1:
            facts |= {
                "progress": float(first.progress[k]),
                "progress_fraction": float(first.progress[k] / self.total),
                "ticks": int(first.ticks[k]),
                "success": row.success,
                "success_rate": row.success_rate,
            }
        else:
            facts |= {
                "progress_fraction": float(outcome.mean_fraction[k]),
                "success": row.success,
                "success_rate": row.success_rate,
                "tracks": [
                    {
                        "track": track.name,
                        "progress_fraction": float(outcome.fractions[k, t]),
                        "success": bool(outcome.tracks[t].success[k]),
                        "ticks": int(outcome.tracks[t].ticks[k]),
                    }
                    for t, track in enumerate(self.tracks)
                ],
            }
            if self.training_set is not None and self.training_set.resample_every:
                write_text_atomic(self.folder / TRACK_COPY, track_text(self.track))
        facts |= {
            "noise_seed": {
                "entropy": self.config.run.seed,
                "spawn_key": list(noise_seed(self.config.run.seed, g, i).spawn_key),
            },
            "provenance": self.provenance,
        }
        write_best(self.folder / BEST, self.setup, genes, facts)
        s = self.setup  # (a replay's backend is the default one, as for a best.yaml read back)
        self.best_driver = Controller(
            Setup(s.track, s.vehicle, s.sensor, s.network, s.episode),
            np.array(genes, dtype=float),
            g,
            self.folder / BEST,
            noise_seed(self.config.run.seed, g, i),
        )

    def _record(self, leaders: Leaders) -> int:
        """best.mp4, the plots and, with run.record_every, progress.mp4 (run_end.record_run)."""
        warming = getattr(self, "_warming", None)
        return run_end.record_run(
            self.folder,
            self.config.run,
            self.setup,
            self.best_driver,
            leaders,
            self.reporter,
            warming,
        )

    def _kept_generation(self, known: int) -> int:
        """The generation of the checkpoint on disk: `known`, or one later when a signal
        came between writing it and counting it."""
        try:
            return max(known, read_checkpoint(self.folder).generation)
        except RunFileError:
            return known

    def recording_missing(self) -> bool:
        """True when run.record is on and best.mp4 or a plot of a finished run is missing."""
        return run_end.recording_missing(self.config.run, self.folder)
