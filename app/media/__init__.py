"""Pictures and films: the one renderer, SDL's set-up, H.264 MP4s and the PNG plots."""
