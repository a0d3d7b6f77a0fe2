"""Saved drivers: controllers read from best.yaml, replays of their episodes, their
readings at a pose."""
