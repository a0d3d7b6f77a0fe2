"""What made a run: the versions of symnav and its numeric stack, the track's hash, the time.

best.yaml and checkpoint.yaml carry `provenance`; the run folder keeps `track.yaml`, the
canonical text of the track it trained on, whose sha256 is `provenance.track_sha256`.
"""

from __future__ import annotations

import hashlib
import platform
from datetime import datetime, timezone
from importlib import metadata

from symnav.tracks import track_file
from symnav.tracks.model import Track

_PACKAGES = ("symnav", "numpy", "pymunk", "numba")


def track_text(track: Track) -> str:
    """The canonical YAML of `track` (what a run folder's track.yaml holds)."""
    return track_file.dumps(track)


def track_sha256(track: Track) -> str:
    """sha256 of the track's canonical YAML: equal tracks, equal hashes, whatever the file."""
    return hashlib.sha256(track_text(track).encode("utf-8")).hexdigest()


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"


def provenance(track: Track) -> dict[str, str]:
    """`{symnav, python, numpy, pymunk, numba, track_sha256, created}` for a run on `track`."""
    versions = {name: _version(name) for name in _PACKAGES}
    return {
        "symnav": versions["symnav"],
        "python": platform.python_version(),
        "numpy": versions["numpy"],
        "pymunk": versions["pymunk"],
        "numba": versions["numba"],
        "track_sha256": track_sha256(track),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def set_sha256(tracks: list[Track]) -> str:
    """What identifies a run's tracks: the track's sha256 for one, for a set the sha256 of its
    tracks' sha256s, one a line in order."""
    shas = [track_sha256(t) for t in tracks]
    if len(shas) == 1:
        return shas[0]
    return hashlib.sha256("\n".join(shas).encode("ascii")).hexdigest()
