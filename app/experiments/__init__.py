"""Suites of runs: the suite file, its claims and their verdicts, statistics, reproduce and
the report."""
