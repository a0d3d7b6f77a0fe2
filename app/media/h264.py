"""The H.264 encoder's settings symnav films with: libx264's preset and tune, and the ones
`symnav record --preset/--tune` offers (libx264's own names). A module of its own, without
PyAV, so that the command line can name them at start-up.

The defaults were chosen by measurement (docs/performance.md, Recording): `ultrafast` is the
one preset with which `symnav record` films map6's best run (564 frames at 1160 x 760) at
more than 250 frames/s as a whole process here (about 290), for a 3.4 MB file; `veryfast`
makes it 0.9 MB (1.6 MB with `zerolatency`) at about 180 frames/s. A tune changes nothing
measurable for `ultrafast`, which already has no B-frames and no lookahead.
"""

from __future__ import annotations

PRESET = "ultrafast"
TUNE = "none"
PRESETS = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow")
TUNES = ("none", "zerolatency", "animation", "stillimage", "film")
"""`none`: no tune."""
CRF = 23
"""libx264's constant rate factor (its default): lower is better and bigger."""
