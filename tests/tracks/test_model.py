"""The track model's shared pieces: ParamError (every layer's parameter error)."""

from __future__ import annotations

import pickle

import pytest

from symnav.tracks.model import ParamError


def test_param_error_reads_name_then_message():
    error = ParamError("lf", "lf + lr must not exceed the car length 40.0 (got 44.0)", ["lr"])
    assert str(error) == "lf: lf + lr must not exceed the car length 40.0 (got 44.0)"
    assert (error.name, error.related) == ("lf", ("lr",))
    with pytest.raises(ValueError):
        raise error


def test_param_error_survives_pickling():
    """Worker processes send exceptions back pickled."""
    error = pickle.loads(pickle.dumps(ParamError("beams", "must be >= 1 (got 0)", ("model",))))
    assert (error.name, error.message, error.related) == (
        "beams",
        "must be >= 1 (got 0)",
        ("model",),
    )
    assert str(error) == "beams: must be >= 1 (got 0)"
