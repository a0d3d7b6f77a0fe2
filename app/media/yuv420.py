"""RGB frames to planar YUV 4:2:0, the H.264 encoder's input, in one compiled pass.

BT.601 with limited range (Y 16-235, U and V 16-240), the conversion FFmpeg's swscale applies
by default and decoders assume for untagged video, in integer arithmetic:
``Y = (66 R + 129 G + 25 B + 128) >> 8 + 16`` per pixel, and U, V from each 2 x 2 block's sum,
``U = (-38 R - 74 G + 112 B + 4 * 128) >> 10 + 128`` (likewise V), so chroma is the block's mean.
swscale's RGB to YUV 4:2:0 is about as fast, but it holds Python's lock for nothing here and
takes RGB byte orders at different speeds; this kernel releases the lock (``nogil``), so the
recorder converts one frame while it draws the next (app/media/record.py).

Compiled on the first call (and cached on disk, like the other kernels); importing compiles
nothing.
"""

from __future__ import annotations

import numpy as np

from symnav.tracks.infra.jit import kernel

LAYOUTS: dict[str, tuple[int, int, int, int]] = {
    "BGRX": (4, 2, 1, 0),  # a 32-bit pygame surface's own memory: B, G, R, unused
    "RGBX": (4, 0, 1, 2),
    "RGB": (3, 0, 1, 2),
}
"""Pixel layouts: (bytes a pixel, offset of R, of G, of B)."""


@kernel(nogil=True)
def _convert(rows, bpp, ro, go, bo, y, u, v):  # pragma: no cover  (compiled)
    height, width = y.shape
    for j in range(0, height, 2):
        top = rows[j]
        bottom = rows[j + 1]
        y0 = y[j]
        y1 = y[j + 1]
        uj = u[j // 2]
        vj = v[j // 2]
        for i in range(0, width, 2):
            a = i * bpp
            b = a + bpp
            r00, g00, b00 = np.int32(top[a + ro]), np.int32(top[a + go]), np.int32(top[a + bo])
            r01, g01, b01 = np.int32(top[b + ro]), np.int32(top[b + go]), np.int32(top[b + bo])
            r10, g10, b10 = (
                np.int32(bottom[a + ro]),
                np.int32(bottom[a + go]),
                np.int32(bottom[a + bo]),
            )
            r11, g11, b11 = (
                np.int32(bottom[b + ro]),
                np.int32(bottom[b + go]),
                np.int32(bottom[b + bo]),
            )
            y0[i] = (66 * r00 + 129 * g00 + 25 * b00 + 4224) >> 8
            y0[i + 1] = (66 * r01 + 129 * g01 + 25 * b01 + 4224) >> 8
            y1[i] = (66 * r10 + 129 * g10 + 25 * b10 + 4224) >> 8
            y1[i + 1] = (66 * r11 + 129 * g11 + 25 * b11 + 4224) >> 8
            rs = r00 + r01 + r10 + r11
            gs = g00 + g01 + g10 + g11
            bs = b00 + b01 + b10 + b11
            uj[i // 2] = (-38 * rs - 74 * gs + 112 * bs + 131584) >> 10
            vj[i // 2] = (112 * rs - 94 * gs - 18 * bs + 131584) >> 10


def planes(frame: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Y (H, W), U and V (H/2, W/2) views of a YUV 4:2:0 frame (3H/2, W) uint8, the layout
    PyAV's ``VideoFrame.from_ndarray(frame, format="yuv420p")`` takes."""
    height, width = frame.shape[0] * 2 // 3, frame.shape[1]
    quarter = height * width // 4
    chroma = frame[height:].reshape(-1)
    return (
        frame[:height],
        chroma[:quarter].reshape(height // 2, width // 2),
        chroma[quarter:].reshape(height // 2, width // 2),
    )


def to_yuv420(image: np.ndarray, layout: str, out: np.ndarray | None = None) -> np.ndarray:
    """`image` (H, W, bytes a pixel) or (H, W * bytes a pixel) uint8 in `layout` (LAYOUTS), H
    and W even, as a YUV 4:2:0 frame (3H/2, W) uint8, written into `out` when given."""
    bpp, ro, go, bo = LAYOUTS[layout]
    if image.dtype != np.uint8:
        raise ValueError(f"expected uint8 pixels (got {image.dtype})")
    height = image.shape[0]
    width = image.shape[1] if image.ndim == 3 else image.shape[1] // bpp
    if (image.ndim == 3 and image.shape[2] != bpp) or (image.ndim == 2 and image.shape[1] % bpp):
        raise ValueError(f"expected {bpp} bytes a pixel for {layout} (got shape {image.shape})")
    if image.ndim not in (2, 3) or height % 2 or width % 2 or height < 2 or width < 2:
        raise ValueError(f"expected even sides of at least 2 (got shape {image.shape})")
    rows = np.ascontiguousarray(image).reshape(height, width * bpp)
    if out is None:
        out = np.empty((height * 3 // 2, width), np.uint8)
    elif out.shape != (height * 3 // 2, width) or out.dtype != np.uint8:
        raise ValueError(f"out must be ({height * 3 // 2}, {width}) uint8 (got {out.shape})")
    y, u, v = planes(out)
    _convert(rows, bpp, ro, go, bo, y, u, v)
    return out


def convert_rect(
    pixels: np.ndarray, layout: str, out: np.ndarray, box: tuple[int, int, int, int]
) -> None:
    """Convert only the rectangle `box` = (x0, y0, x1, y1) of `pixels` (H, W * bytes a pixel)
    into the YUV 4:2:0 frame `out` (3H/2, W); its corners must be even."""
    x0, y0, x1, y1 = box
    if x0 % 2 or y0 % 2 or x1 % 2 or y1 % 2:
        raise ValueError(f"the box's corners must be even (got {box})")
    if x1 <= x0 or y1 <= y0:
        return
    bpp, ro, go, bo = LAYOUTS[layout]
    y, u, v = planes(out)
    _convert(
        pixels[y0:y1, x0 * bpp : x1 * bpp],
        bpp,
        ro,
        go,
        bo,
        y[y0:y1, x0:x1],
        u[y0 // 2 : y1 // 2, x0 // 2 : x1 // 2],
        v[y0 // 2 : y1 // 2, x0 // 2 : x1 // 2],
    )
