"""The `symnav` command line: its parser and the dispatch to each command (main)."""
