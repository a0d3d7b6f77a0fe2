"""The command line for tracks, sensing and config: output, exit codes, errors."""

from __future__ import annotations

import json
import os

import pytest

from symnav.app.cli.main import main
from symnav.tracks import track_file


def test_tracks_list(capsys):
    assert main(["tracks", "list"]) == 0
    names = [*(f"map{i}" for i in range(1, 11)), "map10-tight"]  # natural order
    assert capsys.readouterr().out.split() == names


def test_validate_ok_and_bad(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(track_file.dumps(track_file.load("map1")).replace("radius: 30", "radius: -3"))
    assert main(["tracks", "validate", "map1", "map6"]) == 0
    assert main(["tracks", "validate", "map1", str(bad)]) == 2
    captured = capsys.readouterr()
    line = next(n for n, t in enumerate(bad.read_text().splitlines(), 1) if "radius" in t)
    assert captured.err.strip().startswith(f"{bad}:{line}:")
    assert "goal.radius: must be > 0 (got -3)" in captured.err
    assert "Traceback" not in captured.err


def test_validate_missing_file(tmp_path, capsys):
    assert main(["tracks", "validate", str(tmp_path / "nope.yaml")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_generate_is_deterministic_and_valid(tmp_path):
    a, b, c = tmp_path / "a.yaml", tmp_path / "b.yaml", tmp_path / "c.yaml"
    assert main(["tracks", "generate", "--seed", "11", "-o", str(a)]) == 0
    assert main(["tracks", "generate", "--seed", "11", "-o", str(b)]) == 0
    assert main(["tracks", "generate", "--seed", "12", "-o", str(c)]) == 0
    assert a.read_text() == b.read_text() != c.read_text()
    track_file.load(a)


def test_sense_json(capsys):
    args = ["sense", "map1", "--x", "100", "--y", "140", "--heading", "0", "--beams", "5"]
    assert main([*args, "--json"]) == 0
    reading = json.loads(capsys.readouterr().out)
    assert set(reading) == {"origin", "angles_deg", "ranges", "max_range", "sensor"}
    assert reading["origin"] == [120.0, 140.0]  # the front centre of a 40 px car
    assert reading["angles_deg"] == [-90.0, -45.0, 0.0, 45.0, 90.0]
    assert reading["max_range"] == 240.0  # 3 lane widths of 80 px
    up, _, ahead, _, down = reading["ranges"]
    assert up == pytest.approx(40.0) and down == pytest.approx(40.0)  # walls at y = 100, 180
    assert ahead == pytest.approx(240.0)


def test_sense_pose_in_a_wall_is_refused(capsys):
    assert main(["sense", "map1", "--x", "100", "--y", "105", "--heading", "0"]) == 2
    err = capsys.readouterr().err
    assert "touches a wall or obstacle" in err and "Traceback" not in err


def test_sense_pose_outside_the_world_is_refused(capsys):
    assert main(["sense", "map6", "--x", "-500", "--y", "-500", "--heading", "0"]) == 2
    err = capsys.readouterr().err
    assert "car at (-500, -500) heading 0 deg touches a wall or obstacle" in err
    assert "Traceback" not in err


def test_sense_pose_inside_an_obstacle_is_refused(tmp_path, capsys):
    room = tmp_path / "room.yaml"
    room.write_text(
        "format: 1\nsize: [600, 400]\nstart: {position: [100, 200], heading: 0}\n"
        "goal: {position: [500, 200], radius: 20}\nwalls: []\n"
        "obstacles:\n  - {x: 200, y: 100, width: 200, height: 200}\n"
    )
    assert main(["sense", str(room), "--x", "100", "--y", "200", "--heading", "0"]) == 0
    capsys.readouterr()
    assert main(["sense", str(room), "--x", "300", "--y", "200", "--heading", "30"]) == 2
    err = capsys.readouterr().err
    assert "car at (300, 200) heading 30 deg touches a wall or obstacle" in err
    assert "Traceback" not in err


def test_validate_refuses_start_and_goal_inside_an_obstacle(tmp_path, capsys):
    track = tmp_path / "inside.yaml"
    track.write_text(
        "format: 1\nsize: [600, 400]\nstart: {position: [250, 200], heading: 0}\n"
        "goal: {position: [350, 200], radius: 20}\nwalls: []\n"
        "obstacles:\n  - {x: 200, y: 100, width: 200, height: 200}\n"
    )
    assert main(["tracks", "validate", str(track)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{track}:3:") and "touches a wall or obstacle" in err


def test_config_show_prints_units(capsys):
    assert main(["config", "show", "--set", "ga.population=20"]) == 0
    out = capsys.readouterr().out
    assert "  population: 20  # [chromosomes] population size" in out
    assert "  speed: 4.0  # [px/tick] constant forward speed" in out


def test_bad_set_exits_2(capsys):
    assert main(["config", "show", "--set", "sensor.beams=0"]) == 2
    assert "--set sensor.beams=0: sensor.beams: must be >= 1 (got 0)" in capsys.readouterr().err


def test_an_unexpected_exception_is_one_line_and_a_log(tmp_path, monkeypatch, capsys):
    """A bug in symnav prints one line naming a log that holds the traceback; exit 70."""
    from symnav.app.cli import main as cli
    from symnav.app.cli import tracks as cli_tracks

    def broken(args):
        raise ZeroDivisionError("division by zero\nsecond line")

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(cli_tracks, "cmd_tracks_list", broken)
    assert cli.main(["tracks", "list"]) == 70
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(
        "symnav: internal error (ZeroDivisionError: division by zero); this is a bug in symnav"
    )
    (log,) = (tmp_path / "cache" / "symnav").glob("symnav-crash-*.log")
    assert f"the traceback is in {log}" in err
    text = log.read_text(encoding="utf-8")
    assert "command: symnav tracks list" in text and "Traceback" in text
    assert "ZeroDivisionError: division by zero" in text


def test_the_log_of_a_command_line_with_a_byte_that_is_not_utf8_is_written(tmp_path, monkeypatch):
    """Python decodes such a byte of argv to a surrogate; the log keeps it as an escape."""
    from symnav.app.runs.crash_report import write_log

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    log = write_log(ZeroDivisionError("x"), ["train", "--set", "track.name=\udcff"])
    assert log is not None and log.parent == tmp_path / "cache" / "symnav"
    assert "command: symnav train --set track.name=\\udcff" in log.read_text(encoding="utf-8")


def test_a_set_value_with_a_byte_that_is_not_utf8_is_refused_in_one_line(capfd):
    assert main(["config", "show", "--set", "track.name=\udcff"]) == 2
    err = capfd.readouterr().err  # (how the byte itself shows depends on stderr's encoding)
    assert err.startswith("--set track.name=") and err.count("\n") == 1
    assert err.endswith(": track.name: cannot read the value: not UTF-8 text: the byte 0xff\n")


@pytest.mark.parametrize("name", ["pymunk", "matplotlib.ticker"])
def test_a_missing_package_is_named_not_reported_as_a_bug(monkeypatch, capsys, name):
    from symnav.app.cli import main as cli
    from symnav.app.cli import tracks as cli_tracks

    def without(args):
        raise ModuleNotFoundError(f"No module named {name!r}", name=name)

    monkeypatch.setattr(cli_tracks, "cmd_tracks_list", without)
    assert cli.main(["tracks", "list"]) == 1
    err = capsys.readouterr().err
    top = name.partition(".")[0]
    assert err.count("\n") == 1 and "internal error" not in err
    assert err.startswith(f"symnav: cannot import the package {top!r}, which symnav needs (")
    assert "pip install --force-reinstall symnav" in err


def test_a_missing_module_of_symnav_itself_is_a_bug(tmp_path, monkeypatch, capsys):
    from symnav.app.cli import main as cli
    from symnav.app.cli import tracks as cli_tracks

    def without(args):
        raise ModuleNotFoundError("No module named 'symnav.app.gone'", name="symnav.app.gone")

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(cli_tracks, "cmd_tracks_list", without)
    assert cli.main(["tracks", "list"]) == 70
    assert "internal error (ModuleNotFoundError" in capsys.readouterr().err


def test_a_package_the_command_line_itself_imports_missing_is_one_line():
    """PyYAML absent: the command line's own imports fail before its error handling exists."""
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['yaml'] = None; "
        "from symnav.app.entry import main; sys.exit(main())"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, "tracks", "list"], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 1 and done.stdout == ""
    assert done.stderr.startswith("symnav: cannot import the package 'yaml', which symnav needs")
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr


def test_a_temporary_file_a_stop_cut_short_is_gone_when_the_command_ends(tmp_path, monkeypatch):
    """Ctrl-C between making a temporary file and the block that deletes it on failure: the
    command's end removes it (the stop itself is reported as ever, 130)."""
    from symnav.app.cli import main as cli
    from symnav.app.cli import tracks as cli_tracks
    from symnav.tracks.infra import atomic_file

    def interrupted(args):
        fd, _ = atomic_file.open_temporary(tmp_path / "history.csv")  # made, then the stop
        os.close(fd)
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_tracks, "cmd_tracks_list", interrupted)
    assert cli.main(["tracks", "list"]) == 130
    assert list(tmp_path.iterdir()) == []


def test_api_seed_is_checked(train_tiny_run, tmp_path):
    from symnav.app import api
    from symnav.tracks.model import ParamError

    folder = train_tiny_run(tmp_path / "run")
    for seed in (-1, 1.5, True, 2**64):
        with pytest.raises(ParamError, match=r"^seed: must be a whole number from 0 to 2\*\*64"):
            api.evaluate(folder, seed=seed)
    assert api.evaluate(folder, seed=2**64 - 1)["ticks"] >= 1


def test_tracks_generate_takes_the_held_out_options(tmp_path, capsys):
    out = tmp_path / "g.yaml"
    args = ["tracks", "generate", "--seed", "3", "--branches", "2", "--steps", "2"]
    assert main([*args, "--lane-widths", "70,120", "--obstacles-both-sides", "-o", str(out)]) == 0
    track = track_file.load(out)
    assert 70 <= track.lane_width <= 120
    assert "branches=2, steps=2" in track.description
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        main(["tracks", "generate", "--seed", "3", "--lane-widths", "1,x"])
    assert exit_.value.code == 2
    assert capsys.readouterr().err == (
        "symnav tracks generate: error: argument --lane-widths: expected LOW,HIGH in px, e.g. "
        "70,120 (got '1,x') (see symnav tracks generate --help)\n"
    )
    assert main(["tracks", "generate", "--seed", "3", "-o", str(tmp_path / "g.csv")]) == 2
    assert "the track file name must end in .yaml or .yml" in capsys.readouterr().err


@pytest.mark.slow
def test_a_closed_standard_output_is_one_line_not_an_internal_error(tmp_path):
    import subprocess
    import sys

    code = "import sys; from symnav.app.cli.main import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run(
        [sys.executable, "-c", code, "tracks", "generate", "--seed", "1"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=120,
        pass_fds=(), close_fds=True, preexec_fn=lambda: __import__("os").close(1),
    )  # fmt: skip
    assert done.returncode == 1
    assert done.stderr == "symnav: cannot write standard output: it is closed\n"


def _symnav(args: list[str], stdout):
    """`symnav ARGS` in a subprocess, its standard output `stdout`."""
    import subprocess
    import sys

    code = "import sys; from symnav.app.cli.main import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        stdout=stdout, stderr=subprocess.PIPE, text=True, timeout=120,
    )  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(
    "args", [["tracks", "list"], ["--version"], ["--help"], ["config", "show"]]
)
def test_a_full_standard_output_is_one_line_naming_it(args):
    with open("/dev/full", "w") as full:
        done = _symnav(args, full)
    assert done.returncode == 1
    assert done.stderr == "symnav: cannot write standard output: No space left on device\n"


def test_a_name_too_long_is_named_in_the_message(tmp_path, capsys):
    path = tmp_path / ("a" * 300 + ".yaml")
    assert main(["tracks", "generate", "--seed", "1", "-o", str(path)]) == 1
    assert capsys.readouterr().err == f"symnav: cannot write {path}: File name too long\n"


def test_a_run_folder_under_a_file_is_bad_input(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    out = tmp_path / "file" / "run"
    assert main(["train", "--track", "map1", "--out", str(out), "-q", "--no-record"]) == 2
    assert capsys.readouterr().err == (
        f"symnav: train: cannot make {out}: a parent is not a folder\n"
    )


@pytest.mark.parametrize(
    ("argv", "argument", "expected"),
    [
        (["tracks", "validate", ""], "PATH_OR_NAME", "a name or a path"),
        (["tracks", "show", "", "-o", "x.png"], "TRACK", "a name or a path"),
        (["train", "--config", ""], "--config", "a name or a path"),
        (["train", "--out", ""], "--out", "a path"),
        (["evaluate", ""], "BEST_YAML", "a path"),
        (["evaluate", "runs/x", "--track", ""], "--track", "a name or a path"),
        (["record", "runs/x", "-o", ""], "-o/--output", "a path"),
        (["plot", ""], "RUN_DIR", "a path"),
        (["report", ""], "DIR", "a path"),
        (["reproduce", "--suite", ""], "--suite", "a name or a path"),
    ],
)
def test_an_empty_path_or_name_is_refused_not_read_as_the_working_folder(
    capsys, argv, argument, expected
):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"error: argument {argument}: expected {expected} (got '')" in err
    assert err.count("\n") == 1
