"""Run every benchmark in turn (make bench); each prints a markdown table."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPTS = ["bench_core.py", "bench_frequency.py", "bench_graph.py", "bench_recorder.py", "bench_optimizer.py"]


def main() -> int:
    rc = 0
    for s in SCRIPTS:
        p = HERE / s
        if not p.exists():
            continue
        print(f"\n## {s}\n", flush=True)
        rc |= subprocess.call([sys.executable, str(p), *sys.argv[1:]])
    return rc


if __name__ == "__main__":
    sys.exit(main())
