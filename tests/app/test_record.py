"""symnav record: an MP4 decoded again with PyAV, frame by frame, and its atomic rename."""

from __future__ import annotations

import json
import os
from pathlib import Path

import av
import numpy as np
import pytest
import yaml

from symnav.agents.episode import Simulation
from symnav.app.cli.main import main
from symnav.app.media import record
from symnav.app.media.record import Framer, Mp4Writer, film_episode, record_best, record_episodes
from symnav.app.replay.controller import load_controller, replay
from symnav.physics.vehicle import front_centres

SMALL = (240, 160)  # [px] frame size of most tests: quick to encode and decode


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, train_tiny_run) -> Path:
    return train_tiny_run(tmp_path_factory.mktemp("run") / "run")


def _decode(path: Path) -> tuple[av.video.stream.VideoStream, list[np.ndarray]]:
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
        info = (stream.codec_context.name, stream.codec_context.pix_fmt, stream.average_rate)
        return info, frames


def test_an_episode_gives_ticks_plus_one_frames_of_h264_yuv420p(run_dir, tmp_path):
    out = tmp_path / "best.mp4"
    summary = record_best(run_dir, out, fps=10, size=SMALL, hold=0)
    (episode,) = summary.episodes
    assert summary.frames == episode.frames == episode.ticks + 1
    assert summary.ticks == episode.ticks > 1
    (codec, pix_fmt, rate), frames = _decode(out)
    assert (codec, pix_fmt, rate) == ("h264", "yuv420p", 10)
    assert len(frames) == summary.frames
    assert frames[0].shape == (SMALL[1], SMALL[0], 3) and summary.size == SMALL
    changes = [np.abs(a.astype(int) - b).mean() for a, b in zip(frames[:-1], frames[1:])]
    assert min(changes) > 0  # the car moves every tick
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 5 * np.median(changes)


def test_the_last_frame_is_held_and_odd_sizes_become_even(run_dir, tmp_path):
    out = tmp_path / "held.mp4"
    summary = record_best(run_dir / "best.yaml", out, fps=8, size=(201, 151), hold=0.5)
    assert summary.size == (202, 152)
    (episode,) = summary.episodes
    assert summary.frames == episode.ticks + 1 + 4
    _, frames = _decode(out)
    assert len(frames) == summary.frames and frames[0].shape == (152, 202, 3)
    tail = np.stack(frames[-5:]).astype(int)
    assert np.abs(tail - tail[0]).mean() < 0.5  # the same picture, up to coding noise


def test_summary_agrees_with_evaluate(run_dir, tmp_path, capsys):
    summary = record_best(run_dir, tmp_path / "a.mp4", size=SMALL, hold=0)
    assert main(["evaluate", str(run_dir / "best.yaml"), "--json"]) == 0
    evaluated = json.loads(capsys.readouterr().out)
    (episode,) = summary.episodes
    assert episode.ticks == evaluated["ticks"]
    assert episode.success == evaluated["success"]
    assert episode.fitness == pytest.approx(evaluated["fitness"])
    assert episode.generation == yaml.safe_load((run_dir / "best.yaml").read_text())["generation"]


def test_filmed_frames_match_the_replay_pose_by_pose(run_dir):
    controller = load_controller(run_dir)
    simulation = Simulation(controller.setup, 1)
    framer = Framer(controller.setup, simulation.total, controller.generation)
    snaps = []
    seed = np.random.SeedSequence(0)
    outcome = film_episode(simulation, controller.genes, seed, framer, snaps.append)
    whole = replay(simulation, controller.genes, np.random.SeedSequence(0))
    assert len(snaps) == whole.ticks + 1 == int(outcome.ticks[0]) + 1
    for k in (0, 1, len(snaps) // 2, len(snaps) - 1):
        s = snaps[k]
        np.testing.assert_allclose(s.cars[0], whole.poses[k, :3])
        np.testing.assert_allclose(s.beams.ranges[0], whole.ranges[k])
        origin = front_centres(whole.poses[k : k + 1], controller.setup.vehicle)
        np.testing.assert_allclose(s.beams.origins, origin)  # beams start where they were read
        assert len(s.trail) == k + 1
    hud = dict(snaps[-1].hud)
    assert hud["tick"] == str(whole.ticks) and hud["generation"] == str(controller.generation)
    assert hud["result"] in ("goal", "crashed", "tick cap", "stalled")
    assert dict(snaps[0].hud)["fitness"] == "0.0" and "result" not in dict(snaps[0].hud)
    assert float(hud["fitness"]) == pytest.approx(float(outcome.fitness[0]), abs=0.05)


def test_generations_go_into_one_video_one_after_another(run_dir, tmp_path):
    controller = load_controller(run_dir)
    genes = controller.genes
    out = tmp_path / "progress.mp4"
    summary = record_episodes(
        controller.setup, [(1, np.zeros_like(genes)), (2, genes)], out, fps=10, size=SMALL, hold=0.3
    )
    assert [e.generation for e in summary.episodes] == [1, 2]
    assert [e.frames for e in summary.episodes] == [e.ticks + 1 + 3 for e in summary.episodes]
    assert summary.frames == sum(e.frames for e in summary.episodes)
    _, frames = _decode(out)
    assert len(frames) == summary.frames


def test_the_final_name_appears_only_when_the_video_is_complete(run_dir, tmp_path, monkeypatch):
    out = tmp_path / "best.mp4"
    seen = []
    original = Mp4Writer.write_surface

    def spy(self, surface, changed=None):
        seen.append((out.exists(), self.partial.exists()))
        original(self, surface, changed)

    monkeypatch.setattr(Mp4Writer, "write_surface", spy)
    record_best(run_dir, out, size=SMALL, hold=0)
    assert seen and all(s == (False, True) for s in seen)
    assert out.is_file() and [p.name for p in tmp_path.iterdir()] == ["best.mp4"]
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's private 0600


def test_a_crash_while_recording_keeps_the_old_file_and_no_partial(run_dir, tmp_path, monkeypatch):
    out = tmp_path / "best.mp4"
    out.write_bytes(b"old video")
    calls = []

    def failing_draw(self, snapshot=None):
        calls.append(1)
        if len(calls) > 5:
            raise KeyboardInterrupt
        return original(self, snapshot)

    original = record.Renderer.draw
    monkeypatch.setattr(record.Renderer, "draw", failing_draw)
    with pytest.raises(KeyboardInterrupt):
        record_best(run_dir, out, size=SMALL)
    assert out.read_bytes() == b"old video"
    assert [p.name for p in tmp_path.iterdir()] == ["best.mp4"]


def test_writer_refuses_odd_sizes_and_wrong_frames(tmp_path):
    with pytest.raises(ValueError, match="even"):
        Mp4Writer(tmp_path / "x.mp4", (101, 100))
    with Mp4Writer(tmp_path / "y.mp4", (64, 48), fps=5) as writer:
        with pytest.raises(ValueError, match="shape"):
            writer.write(np.zeros((64, 48, 3), np.uint8))
        writer.write(np.zeros((48, 64, 3), np.uint8))
        writer.write(np.full((48, 64, 4), 200, np.uint8))
    _, frames = _decode(tmp_path / "y.mp4")
    assert len(frames) == 2 and frames[1].mean() > 150


def test_cli_record_and_its_errors(run_dir, tmp_path, capsys):
    out = tmp_path / "cli.mp4"
    args = ["record", str(run_dir), "-o", str(out), "--fps", "5", "--size", "160x120"]
    assert main([*args, "--hold", "0"]) == 0
    assert "frames" in capsys.readouterr().err and out.is_file()
    assert main(["record", str(run_dir), "-o", str(tmp_path / "sub" / "x.mp4")]) == 2
    sub = tmp_path / "sub"
    assert capsys.readouterr().err == (
        f"symnav: cannot write {sub / 'x.mp4'}: folder {sub} does not exist\n"
    )
    for name in ("best.yaml", "history.csv", "checkpoint.npz", "config.yaml"):
        before = (run_dir / name).read_bytes()
        assert main(["record", str(run_dir), "-o", str(run_dir / name)]) == 2  # never a run file
        err = capsys.readouterr().err
        assert err.startswith("symnav: record: the video file name must end in .mp4 (got ")
        assert (run_dir / name).read_bytes() == before
    copy = tmp_path / "same.mp4"
    copy.write_bytes((run_dir / "best.yaml").read_bytes())
    assert main(["record", str(copy), "-o", str(copy)]) == 2  # never over its own input
    assert capsys.readouterr().err.startswith(f"symnav: {copy} is the input {copy}")
    assert main(["record", str(tmp_path), "-o", str(tmp_path / "n.mp4")]) == 2
    assert "no best.yaml" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: 1\n", encoding="utf-8")
    assert main(["record", str(bad), "-o", str(tmp_path / "n.mp4")]) == 2
    assert "bad.yaml:1:1: network: missing (required: " in capsys.readouterr().err
    assert main(["record", str(run_dir), "--track", "nope", "-o", str(tmp_path / "n.mp4")]) == 2
    assert not (tmp_path / "n.mp4").exists()


def test_converting_only_what_changed_gives_every_whole_frame(run_dir):
    """The renderer's `changed` rectangles, converted into the last frame, give the frame
    converted whole, to the bit, through two episodes (a driver and a car that crashes)."""
    from symnav.app.media.render import Renderer
    from symnav.app.media.yuv420 import to_yuv420

    controller = load_controller(run_dir, None, None, ())
    setup = controller.setup
    simulation = Simulation(setup, 1)
    renderer = Renderer(setup.track, exclusive=True)  # repaints only what changed
    painter = Renderer(setup.track)  # repaints the whole frame
    framer = Framer(setup, simulation.total)
    width, height = renderer.size
    kept = np.zeros((height * 3 // 2, width), np.uint8)
    partial = []

    def emit(snapshot):
        surface = renderer.draw(snapshot)
        pixels = np.frombuffer(surface.get_view("1"), np.uint8).reshape(height, -1)
        whole = np.frombuffer(painter.draw(snapshot).get_view("1"), np.uint8).reshape(height, -1)
        assert np.array_equal(pixels, whole)
        if renderer.changed is None:
            to_yuv420(pixels, "BGRX", kept)
        else:
            partial.append(sum(r.width * r.height for r in renderer.changed) / (width * height))
            for rect in renderer.changed:
                record.yuv420.convert_rect(
                    pixels, "BGRX", kept, record._even_box(rect, (width, height))
                )
        assert np.array_equal(kept, to_yuv420(pixels, "BGRX"))

    seed = np.random.SeedSequence(0)
    first = film_episode(simulation, controller.genes, seed, framer, emit)
    frames = len(partial)
    film_episode(simulation, np.zeros_like(controller.genes), seed, framer, emit)
    assert frames >= int(first.ticks[0]) - 1 and len(partial) > frames
    assert np.median(partial) < 0.5  # most frames convert well under half the picture


def test_an_encoder_failure_is_raised_on_the_callers_thread(tmp_path, monkeypatch):
    out = tmp_path / "x.mp4"
    writer = Mp4Writer(out, (64, 48), fps=5)

    def broken(frame=None):
        raise RuntimeError("broken encoder")

    monkeypatch.setattr(writer, "_stream", type("S", (), {"encode": staticmethod(broken)})())
    with pytest.raises(RuntimeError, match="broken encoder"):
        with writer:
            for _ in range(100):  # the queue fills, then the thread's error comes back
                writer.write(np.zeros((48, 64, 3), np.uint8))
    assert list(tmp_path.iterdir()) == []


def test_repeat_needs_a_frame_and_counts_what_it_adds(tmp_path):
    with Mp4Writer(tmp_path / "r.mp4", (64, 48), fps=5) as writer:
        with pytest.raises(ValueError, match="no frame to repeat"):
            writer.repeat(3)
        writer.write(np.full((48, 64, 3), 90, np.uint8))
        writer.repeat(4)
        assert writer.frames == 5
    _, frames = _decode(tmp_path / "r.mp4")
    assert len(frames) == 5 and all(abs(f.mean() - 90) < 2 for f in frames)


def test_preset_and_tune_from_the_command_line(run_dir, tmp_path, capsys):
    out = tmp_path / "fast.mp4"
    args = ["record", str(run_dir), "-o", str(out), "--size", "240x160", "--hold", "0"]
    assert main([*args, "--preset", "ultrafast", "--tune", "none"]) == 0
    info, frames = _decode(out)
    assert info[:2] == ("h264", "yuv420p") and len(frames) > 1
    with pytest.raises(SystemExit) as exited:
        main([*args, "--preset", "placebo"])
    assert exited.value.code == 2
    assert "invalid choice: 'placebo'" in capsys.readouterr().err


def test_a_full_disk_while_filming_names_the_film_not_its_unfinished_file(tmp_path):
    """The encoder's thread meets ENOSPC on the .partial file; the caller is told of OUT."""
    import errno

    from symnav.app.media.record import Mp4Writer
    from symnav.tracks.infra.atomic_file import WriteError

    out = tmp_path / "v.mp4"
    writer = Mp4Writer(out, (16, 16), 5)
    writer._error = OSError(errno.ENOSPC, "No space left on device", str(writer.partial))
    with pytest.raises(WriteError) as info:
        writer.write(np.zeros((16, 16, 3), np.uint8))
    writer.abort()
    assert str(info.value) == f"cannot write {out}: No space left on device"
    assert sorted(p.name for p in tmp_path.iterdir()) == []
