"""The ground floor, which imports nothing else of symnav: atomic writes, bounded source files,
located YAML, parameter errors, the jit shim and the stop signals."""
