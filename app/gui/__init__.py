"""Windows: the one window loop, the viewer and the track editor (with its pygame-free model)."""
