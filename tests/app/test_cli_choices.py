"""The command line's choices and defaults are the domain's: it spells them out (so that
--help stays fast), and this test holds them to their one home."""

from __future__ import annotations

import argparse

from symnav.agents.evaluate import BACKENDS
from symnav.app.cli.main import build_parser
from symnav.physics.sensors import BACKENDS as SENSOR_BACKENDS
from symnav.physics.sensors import BEARINGS, DEFAULT_BEAMS, MODELS
from symnav.tracks.builtin import DEFAULT_TRACK


def _options(command: str) -> dict[str, argparse.Action]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return {o: a for a in sub.choices[command]._actions for o in a.option_strings}


def test_the_evaluation_backends_are_the_domains():
    for command in ("train", "reproduce"):
        assert tuple(_options(command)["--backend"].choices) == BACKENDS, command


def test_the_sense_and_bench_choices_are_the_domains():
    sense = _options("sense")
    assert tuple(sense["--sensor"].choices) == tuple(MODELS)
    assert tuple(sense["--bearing"].choices) == BEARINGS
    assert sense["--beams"].default == DEFAULT_BEAMS
    bench = _options("bench")
    assert tuple(bench["--backend"].choices) == SENSOR_BACKENDS
    assert bench["--track"].default == DEFAULT_TRACK
    assert bench["--beams"].default == DEFAULT_BEAMS


def test_reproduce_seeds_are_bounded_as_a_suites():
    from symnav.app.experiments.suite import MAX_SUITE_SEEDS

    assert _options("reproduce")["--seeds"].type.bounds == (1, MAX_SUITE_SEEDS)
