"""A run folder's files (history, best.yaml, checkpoint), its lock, its provenance and the crash
log of an unexpected error."""
