"""The `symnav` command line: its parser and dispatch (main), and what it does with an
unexpected error (crash_report)."""
