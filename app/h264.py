"""The H.264 encoder's settings symnav films with: libx264's preset and tune, and the ones
`symnav record --preset/--tune` offers (libx264's own names). A module of its own, without
PyAV, so that the command line can name them at start-up.

The defaults were chosen by measurement (docs/performance.md, Recording): `veryfast` with
`zerolatency` (no B-frames, no lookahead) films map6's main job at about 300 frames/s here,
a 1.6 MB file; without the tune it is about 1.3x slower and half the size; `ultrafast` is
faster still and twice the size again.
"""

from __future__ import annotations

PRESET = "veryfast"
TUNE = "zerolatency"
PRESETS = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow")
TUNES = ("none", "zerolatency", "animation", "stillimage", "film")
"""`none`: no tune."""
CRF = 23
"""libx264's constant rate factor (its default): lower is better and bigger."""
