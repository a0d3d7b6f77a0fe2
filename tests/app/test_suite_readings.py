"""Readings of a suite: parsed and checked whole, run only where they change something, and
the paper suite's six as docs/method.md lists them."""

from __future__ import annotations

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from symnav.app.experiments.suite import DEFAULT, SuiteError
from symnav.app.experiments.suite_file import load_suite, parse_suite
from symnav.app.setup.config import load_config, sensor_spec

SUITE = """\
suite: tiny
seeds: 2
generations: 3
set: [ga.population=20]
readings:
  - id: straight
    title: distance in a straight line
    quote: "from the track's starting point"
    literal: true
    set: [episode.progress=straight]
  - id: biased
    title: biases on the baseline
    quote: "the conventional ANN"
    set: [network.bias=true]
    kinds: [unconstrained]
  - id: fill
    title: elitism fills
    quote: "parents + offspring + newcomers"
    set: [ga.elite_children=8]
    settings: [elitism]
experiments:
  - id: e1
    title: Two maps
    kinds: [symmetric, unconstrained]
    readings: [straight, biased]
    settings:
      - {name: a, set: [track.name=map1]}
      - {name: b, set: [track.name=map2]}
    claims:
      - quote: faster
        paper: fewer
        rule: {test: faster_than, kind: symmetric, than: unconstrained}
  - id: e2
    title: Schemes
    kinds: [symmetric]
    set: [sensor.model=camera]
    readings: [fill]
    settings:
      - {name: elitism, set: [ga.selection=elitism]}
      - {name: roulette, set: [ga.selection=roulette]}
    claims:
      - quote: elitism fewest
        paper: fewest
        rule: {test: fewest, kind: symmetric, setting: elitism}
"""


def _suite(text: str = SUITE):
    return parse_suite(text, "tiny.yaml")


def test_runs_are_trained_only_where_a_reading_changes_something():
    runs = _suite().runs()
    folders = [r.folder for r in runs]
    assert len(runs) == 8 + 8 + 4 + 4 + 2  # e1 default, straight, biased; e2 default, fill
    assert folders[:2] == [
        "runs/e1/default/a/symmetric/seed-0",
        "runs/e1/default/a/symmetric/seed-1",
    ]
    biased = [f for f in folders if "/biased/" in f]
    assert biased == [f"runs/e1/biased/{s}/unconstrained/seed-{k}" for s in "ab" for k in (0, 1)]
    assert [f for f in folders if "/fill/" in f] == [
        "runs/e2/fill/elitism/symmetric/seed-0",
        "runs/e2/fill/elitism/symmetric/seed-1",
    ]
    assert {r.reading for r in runs} == {DEFAULT, "straight", "biased", "fill"}


def test_a_reading_changes_only_the_settings_and_kinds_it_names():
    suite = _suite()
    biased, fill, straight = (suite.reading(i) for i in ("biased", "fill", "straight"))
    assert biased.changes("a", "unconstrained") and not biased.changes("a", "symmetric")
    assert fill.changes("elitism", "symmetric") and not fill.changes("roulette", "symmetric")
    assert all(straight.changes(s, k) for s in "ab" for k in ("symmetric", "unconstrained"))
    assert suite.reading(DEFAULT).changes("a", "symmetric")


def test_the_items_of_a_run_come_suite_experiment_setting_reading_then_the_run():
    spec = next(r for r in _suite().runs() if r.reading == "fill")
    assert spec.overrides == (
        "ga.population=20", "sensor.model=camera", "ga.selection=elitism", "ga.elite_children=8",
        "network.kind=symmetric", "run.seed=0", "run.generations=3", "run.workers=1",
        "run.record=false",
    )  # fmt: skip
    config = load_config(None, spec.overrides)
    assert (config.sensor.model, config.ga.elite_children) == ("camera", 8)


def test_readings_are_chosen():
    suite = _suite()
    assert {r.reading for r in suite.with_readings("default").runs()} == {DEFAULT}
    chosen = suite.with_readings("default,fill")
    assert {r.reading for r in chosen.runs()} == {DEFAULT, "fill"}
    assert [r.id for r in chosen.readings_of(chosen.experiments[0])] == [DEFAULT]
    assert suite.with_readings("all").runs() == suite.runs()
    with pytest.raises(SuiteError) as caught:
        suite.with_readings("straight,curved")
    assert str(caught.value).endswith(
        "readings: no reading 'curved' (the suite has default, straight, biased, fill, or all)"
    )


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("readings: [straight, biased]", "readings: [straight, bent]",
         "tiny.yaml:25:26: experiments[0].readings[1]: no reading 'bent' (the suite's: straight, "
         "biased, fill)"),
        ("readings: [straight, biased]", "readings: [straight, straight]",
         "tiny.yaml:25:26: experiments[0].readings[1]: 'straight' is listed twice"),
        ("  - id: fill", "  - id: default",
         "tiny.yaml:16:9: readings[2].id: 'default' is reserved (the suite's own settings, "
         "or all)"),
        ("  - id: fill", "  - id: straight",
         "tiny.yaml:16:9: readings[2].id: a second reading 'straight'"),
        ("settings: [elitism]", "settings: [tournament]",
         "tiny.yaml:20:16: readings[2].settings[0]: no experiment that runs 'fill' has a setting "
         "'tournament' (they have elitism, roulette)"),
        ("kinds: [unconstrained]", "kinds: [odd]",
         "tiny.yaml:15:13: readings[1].kinds[0]: must be one of symmetric, unconstrained "
         "(got 'odd')"),
        ("set: [ga.elite_children=8]", "set: []",
         "tiny.yaml:19:10: readings[2].set: expected a non-empty list of --set items (got [])"),
        ("set: [ga.elite_children=8]", "set: [ga.elite_kids=8]",
         "tiny.yaml:19:11: readings[2].set[0]: ga.elite_kids: unknown key (allowed: population, "
         "crossover_probability, mutation_probability, selection, tournament_size, elite_count, "
         "elite_children, crossover_cut_mean, crossover_cut_std, gene_low, gene_high); "
         "did you mean elite_children?"),
        ("set: [ga.elite_children=8]", "set: [ga.elite_children=11]",
         "tiny.yaml:39:30: experiments[1].settings[0].set: ga.elite_children: must be <= "
         "population - elite_count = 10 (got 11) (with the reading 'fill', symmetric)"),
        ("    literal: true", "    literal: 1",
         "tiny.yaml:9:14: readings[0].literal: expected true or false (got 1)"),
    ],
)  # fmt: skip
def test_a_reading_that_cannot_be_run_is_refused_with_its_place(old, new, message):
    assert old in SUITE
    with pytest.raises(SuiteError) as caught:
        _suite(SUITE.replace(old, new, 1))
    assert str(caught.value) == message


def test_a_bias_on_the_symmetric_network_is_refused_where_a_reading_would_train_one():
    text = SUITE.replace("    kinds: [unconstrained]\n", "")
    with pytest.raises(SuiteError) as caught:
        _suite(text)
    assert "network.bias: a symmetric network has no biases" in str(caught.value)
    assert str(caught.value).endswith("(with the reading 'biased', symmetric)")


# ---- the paper suite's readings, as docs/method.md lists them ---------------------------


@pytest.fixture(scope="module")
def paper():
    return load_suite("paper")


def _runs(paper, experiment: str, reading: str) -> list:
    return [r for r in paper.runs() if r.experiment == experiment and r.reading == reading]


def _config(spec):
    return load_config(None, spec.overrides)


def test_the_paper_suite_has_ten_seeds_and_its_six_readings(paper):
    assert paper.seeds == tuple(range(10))
    assert [(r.id, r.literal) for r in paper.readings] == [
        ("straight_distance", True), ("biased_baseline", True), ("radar_zero_mean", True),
        ("one_draw_success", False), ("elitism_fill", False), ("basic_sensor_selection", False),
    ]  # fmt: skip
    runs_on = {e.id: e.readings for e in paper.experiments}
    assert runs_on == {
        "exp1": ("straight_distance", "biased_baseline"),
        "exp2": (),
        "exp3": (),
        "exp4": ("biased_baseline", "radar_zero_mean", "one_draw_success"),
        "exp5": ("one_draw_success",),
        "exp6": ("elitism_fill", "basic_sensor_selection"),
    }


def test_straight_distance_trains_every_exp1_run_on_the_straight_distance(paper):
    runs = _runs(paper, "exp1", "straight_distance")
    assert len(runs) == 10 * 2 * 10
    assert {_config(r).episode.progress for r in runs} == {"straight"}
    assert {_config(r).episode.progress for r in _runs(paper, "exp1", "default")} == {"geodesic"}


def test_biased_baseline_trains_the_unconstrained_network_with_biases(paper):
    for exp in ("exp1", "exp4"):
        runs = _runs(paper, exp, "biased_baseline")
        assert runs and {r.kind for r in runs} == {"unconstrained"}
        assert {(_config(r).network.kind, _config(r).network.bias) for r in runs} == {
            ("unconstrained", True)
        }


def test_radar_zero_mean_reads_the_medium_radar_as_a_zero_mean_factor(paper):
    runs = _runs(paper, "exp4", "radar_zero_mean")
    assert {r.setting for r in runs} == {"radar_medium"} and len(runs) == 2 * 10
    spec = sensor_spec(_config(runs[0]), 80.0)
    assert (spec.model, spec.noise, spec.noise_mean, spec.noise_std) == (
        "radar_medium", "factor", 0.0, 0.15,
    )  # fmt: skip
    default = next(r for r in _runs(paper, "exp4", "default") if r.setting == "radar_medium")
    spec = sensor_spec(_config(default), 80.0)
    assert (spec.noise, spec.noise_mean, spec.noise_std) == ("additive", 0.0, 0.15)


def test_one_draw_success_retrains_the_noisy_sensors_alone(paper):
    runs = _runs(paper, "exp4", "one_draw_success") + _runs(paper, "exp5", "one_draw_success")
    assert {r.setting for r in runs} == {
        "lidar", "radar_long", "radar_medium", "lidar10", "lidar15", "lidar25", "lidar40",
    }  # fmt: skip
    assert {_config(r).run.success_noise_seeds for r in runs} == {0}
    assert all(not sensor_spec(_config(r), 80.0).noise_free for r in runs)
    assert {_config(r).run.success_noise_seeds for r in _runs(paper, "exp4", "default")} == {10}


def test_exp6_uses_the_camera_and_its_readings_change_what_they_name(paper):
    default = _runs(paper, "exp6", "default")
    assert {(_config(r).sensor.model, _config(r).sensor.beams) for r in default} == {("camera", 25)}
    fill = _runs(paper, "exp6", "elitism_fill")
    assert {r.setting for r in fill} == {"elitism"}
    assert {(_config(r).ga.elite_children, _config(r).sensor.model) for r in fill} == {
        (190, "camera")
    }
    basic = _runs(paper, "exp6", "basic_sensor_selection")
    assert {r.setting for r in basic} == {"tournament", "top_random", "elitism", "roulette"}
    assert {(_config(r).sensor.model, _config(r).sensor.beams) for r in basic} == {("basic", 25)}
    claim = paper.experiment("exp6").claims[0]
    assert claim.rule["among"] == ["top_random", "elitism", "roulette"]


def test_usually_under_five_is_six_of_ten_maps(paper):
    rule = paper.experiment("exp1").claims[1].rule
    assert rule == {"test": "median_at_most", "kind": "symmetric", "value": 4, "at_least": 6}


# ---- fuzz: any value in a reading's place is parsed or refused with one located line ----


_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=True),
    st.text(max_size=8), st.lists(st.text(max_size=6), max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
    st.sampled_from(["straight", "biased", "fill", "elitism", "unconstrained", "[]",
                     "[episode.progress=straight]", "[ga.elite_children=-1]"]),
)  # fmt: skip
_KEYS = st.sampled_from(["id", "title", "quote", "literal", "set", "settings", "kinds", "colour"])


@settings(max_examples=60, deadline=None)
@given(index=st.integers(0, 2), key=_KEYS, value=_VALUES)
def test_any_value_of_a_reading_key_parses_or_is_one_located_line(index, key, value):
    document = yaml.safe_load(SUITE)
    document["readings"][index][key] = value
    text = yaml.safe_dump(document, sort_keys=False)
    try:
        suite = parse_suite(text, "fuzz.yaml")
    except SuiteError as exc:
        message = str(exc)
        assert message.startswith("fuzz.yaml:") and "\n" not in message
        return
    assert all(isinstance(r.overrides, tuple) for r in suite.readings)
    for spec in suite.runs():  # every run it accepted is a config that loads
        load_config(None, spec.overrides)


def test_reproduce_refuses_an_unknown_reading_before_anything_runs(tmp_path, capsys):
    from symnav.app.cli.main import main

    out = tmp_path / "out"
    assert (
        main(["reproduce", "--suite", "quick", "--readings", "default,bogus", "--out", str(out)])
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert err == (
        "symnav: reproduce: --readings: no reading 'bogus' (the suite has default, elitism_fill,"
        " or all)"
    )
    assert "\n" not in err and not out.exists()
