"""Time reading the costliest best.yaml files within best.yaml's bounds (docs/limits.md).

    python examples/best_yaml_bounds.py

Writes one file a case into a temporary folder, each just within MAX_BEST_BYTES or
MAX_BEST_NODES (or far over the latter), and reads each in a fresh process, as
`symnav evaluate` would; prints its size, the process's wall time and peak memory, and the
first words of the refusal.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from symnav.app.runs.best_file import MAX_BEST_BYTES, MAX_BEST_NODES

_READ = """
import sys
from symnav.app.runs.best_file import read_best
from symnav.app.runs.run_folder import RunFileError
try:
    read_best(sys.argv[1])
except RunFileError as exc:
    print(str(exc).partition(": ")[2][:60])
"""


def cases() -> dict[str, str]:
    n, size = MAX_BEST_NODES - 10, MAX_BEST_BYTES - 100
    return {
        "numbers at the node bound": "genes:\n" + "".join(f"- {i * 1e-3:.17g}\n" for i in range(n)),
        "keys at the node bound": "".join(f"k{i}: {i}\n" for i in range(n // 2)),
        "lists at the node bound": "genes: [" + ",".join(["[1, 2, 3]"] * (n // 4)) + "]\n",
        "strings at the node bound": "genes:\n" + f"- {'x' * 150}\n" * n,
        "five times the node bound": "genes:\n" + "".join(f"- {i}\n" for i in range(5 * n)),
        "one string of the byte bound": "genes: " + "a" * size + "\n",
        "a comment of the byte bound": "# " + "c" * size + "\n",
        "a literal block of the byte bound": "genes_base64: |\n" + f"  {'A' * 74}\n" * (size // 77),
    }


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        for name, text in cases().items():
            path = Path(folder) / "best.yaml"
            path.write_text(text[:MAX_BEST_BYTES], encoding="utf-8")
            started = time.perf_counter()
            child = subprocess.Popen(
                [sys.executable, "-c", _READ, str(path)],
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
            said = child.stdout.read().strip()[-80:]
            _, _, usage = os.wait4(child.pid, 0)
            seconds = time.perf_counter() - started
            peak = usage.ru_maxrss / 1024
            size = path.stat().st_size / 2**20
            print(f"{name:34s} {size:5.1f} MiB {seconds:5.2f} s {peak:4.0f} MB  {said}")


if __name__ == "__main__":
    main()
