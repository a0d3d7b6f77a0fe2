"""Every command that takes a track says plainly when the name is no track at all."""

from __future__ import annotations

import pytest

from symnav.app.cli import main


@pytest.fixture(autouse=True)
def _empty_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


def test_validate_misspelt_name(capsys):
    assert main(["tracks", "validate", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("no built-in track or file named 'nope' (built-ins: map1, ")
    assert err.endswith("map9, map10, map10-tight)") and "\n" not in err


def test_validate_missing_file(capsys):
    assert main(["tracks", "validate", "nope.yaml"]) == 2
    assert capsys.readouterr().err.strip() == ("nope.yaml: cannot read: the file does not exist")


def test_show_misspelt_name(tmp_path, capsys):
    assert main(["tracks", "show", "mapp6", "-o", str(tmp_path / "t.png")]) == 2
    assert capsys.readouterr().err.startswith("no built-in track or file named 'mapp6'")
