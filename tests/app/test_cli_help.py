"""The command line itself: help on every option, clean usage errors, quiet broken pipes."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from symnav.app.cli.main import build_parser, main


def _parsers(parser: argparse.ArgumentParser, path: str = "symnav"):
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, f"{path} {name}")


def test_every_option_and_argument_has_help_and_shows_its_default():
    seen = 0
    for path, parser in _parsers(build_parser()):
        text = parser.format_help()
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            seen += 1
            assert action.help, f"{path} {action.option_strings or action.dest}: no help"
            default = action.default
            if action.option_strings and default not in (None, False, [], argparse.SUPPRESS):
                shown = f"{default[0]}x{default[1]}" if isinstance(default, tuple) else default
                assert f"default: {shown}" in " ".join(text.split()), (path, action.dest)
    assert seen > 60


@pytest.mark.parametrize("seeds", ["x", "", "-1", "3-1", "1,1", "1,x", "99999999999"])
def test_compare_seeds_is_a_usage_error(seeds, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["compare", "--seeds", seeds])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "--seeds" in err and "Traceback" not in err


def test_a_closed_pipe_ends_quietly():
    script = "import sys; from symnav.app.cli.main import main; sys.exit(main(['tracks', 'list']))"
    reader = subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        bufsize=0,
    )
    reader.stdout.close()  # like `| head` exiting before symnav writes
    err = reader.stderr.read().decode()
    reader.wait(timeout=60)
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert reader.returncode in (0, 141)


def test_version(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.startswith("symnav ")


def test_record_into_a_folder_is_refused(tmp_path, capsys):
    assert main(["record", str(tmp_path), "-o", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err
