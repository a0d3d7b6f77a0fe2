"""RGB to YUV 4:2:0: the formula exactly, rectangles equal to the whole, close to FFmpeg's."""

from __future__ import annotations

import av
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symnav.app.media.yuv420 import LAYOUTS, convert_rect, planes, to_yuv420


def _reference(rgb: np.ndarray) -> np.ndarray:
    """The module's formula in plain numpy on an (H, W, 3) RGB image."""
    r, g, b = (rgb[..., k].astype(np.int64) for k in range(3))
    y = (66 * r + 129 * g + 25 * b + 128 >> 8) + 16
    h, w = y.shape
    sums = [c.reshape(h // 2, 2, w // 2, 2).sum(axis=(1, 3)) for c in (r, g, b)]
    rs, gs, bs = sums
    u = (-38 * rs - 74 * gs + 112 * bs + 512 >> 10) + 128
    v = (112 * rs - 94 * gs - 18 * bs + 512 >> 10) + 128
    return np.concatenate([y.ravel(), u.ravel(), v.ravel()]).astype(np.uint8).reshape(-1, w)


def _in_layout(rgb: np.ndarray, layout: str) -> np.ndarray:
    bpp, ro, go, bo = LAYOUTS[layout]
    out = np.full(rgb.shape[:2] + (bpp,), 77, np.uint8)  # (the unused byte must not matter)
    out[..., ro], out[..., go], out[..., bo] = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return out


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 12),
    st.integers(1, 12),
    st.sampled_from(sorted(LAYOUTS)),
    st.integers(0, 2**32 - 1),
)
def test_every_layout_gives_the_formula_exactly(half_h, half_w, layout, seed):
    rgb = np.random.default_rng(seed).integers(0, 256, (2 * half_h, 2 * half_w, 3), np.uint8)
    image = _in_layout(rgb, layout)
    expected = _reference(rgb)
    assert np.array_equal(to_yuv420(image, layout), expected)
    flat = image.reshape(image.shape[0], -1)  # (H, W * bytes a pixel), as a surface's memory
    assert np.array_equal(to_yuv420(flat, layout), expected)


def test_the_extremes_stay_in_limited_range():
    black, white = np.zeros((2, 2, 3), np.uint8), np.full((2, 2, 3), 255, np.uint8)
    assert to_yuv420(black, "RGB").ravel().tolist() == [16, 16, 16, 16, 128, 128]
    assert to_yuv420(white, "RGB").ravel().tolist() == [235, 235, 235, 235, 128, 128]


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.lists(st.integers(0, 15), min_size=4, max_size=4))
def test_a_rectangle_converts_as_the_whole_does_there(seed, corners):
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (32, 40, 3), np.uint8)
    image = _in_layout(rgb, "BGRX").reshape(32, -1)
    x0, x1 = sorted(2 * c for c in corners[:2])
    y0, y1 = sorted(2 * c for c in corners[2:])
    before = to_yuv420(_in_layout(rng.integers(0, 256, (32, 40, 3), np.uint8), "BGRX"), "BGRX")
    out = before.copy()
    convert_rect(image, "BGRX", out, (x0, y0, x1, y1))
    whole = to_yuv420(image, "BGRX")
    inside = np.zeros((32, 40), bool)
    inside[y0:y1, x0:x1] = True
    y, u, v = planes(out)
    wy, wu, wv = planes(whole)
    by, bu, bv = planes(before)
    assert np.array_equal(y[inside], wy[inside]) and np.array_equal(y[~inside], by[~inside])
    half = inside[::2, ::2]
    assert np.array_equal(u[half], wu[half]) and np.array_equal(v[~half], bv[~half])
    assert np.array_equal(v[half], wv[half]) and np.array_equal(u[~half], bu[~half])


def test_flat_colours_match_ffmpegs_conversion():
    rng = np.random.default_rng(5)
    blocks = rng.integers(0, 256, (6, 8, 3), np.uint8)
    rgb = np.repeat(np.repeat(blocks, 16, axis=0), 16, axis=1)  # 96 x 128, flat 16 px blocks
    ours = planes(to_yuv420(rgb, "RGB"))
    ffmpeg = av.VideoFrame.from_ndarray(rgb, format="rgb24").reformat(format="yuv420p")
    theirs = planes(ffmpeg.to_ndarray())
    assert np.abs(ours[0].astype(int) - theirs[0]).max() <= 1  # luma everywhere
    # chroma inside each block (FFmpeg's chroma filter reaches across the edges between them)
    inner = np.add.outer(np.arange(48) % 8, np.zeros(64, int)), np.arange(64) % 8
    keep = (inner[0] >= 2) & (inner[0] <= 5) & (inner[1] >= 2) & (inner[1] <= 5)
    for k in (1, 2):
        assert np.abs(ours[k].astype(int) - theirs[k])[keep].max() <= 1


@pytest.mark.parametrize(
    ("image", "layout", "message"),
    [
        (np.zeros((3, 4, 3), np.uint8), "RGB", "even sides"),
        (np.zeros((4, 4, 3), np.float32), "RGB", "uint8"),
        (np.zeros((4, 4, 3), np.uint8), "BGRX", "4 bytes a pixel"),
        (np.zeros((4, 10), np.uint8), "BGRX", "4 bytes a pixel"),
    ],
)
def test_bad_frames_are_refused(image, layout, message):
    with pytest.raises(ValueError, match=message):
        to_yuv420(image, layout)


def test_a_box_with_odd_corners_is_refused():
    with pytest.raises(ValueError, match="even"):
        convert_rect(np.zeros((4, 16), np.uint8), "BGRX", np.zeros((6, 4), np.uint8), (1, 0, 4, 4))
