#!/usr/bin/env python3
"""Time from SIGTERM to goniod's exit while a Modbus client floods it with
tare writes, and whether every acknowledged write was persisted (issue 10:
goal <= 500 ms, nothing acknowledged lost). Runs the test's scenario N times:

    GONIO_BINARY_DIR=$PWD/build python3 bench/sigterm_bench.py [N]
"""
import os
import statistics
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "daemon"))
from test_goniod_sigterm_writes import one_run  # noqa: E402


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    runs = [one_run(r) for r in range(n)]  # fails loudly if a write is lost
    ms = sorted(t * 1000 for _, t in runs)
    print(f"{n} runs, every acknowledged write persisted "
          f"({min(w for w, _ in runs)}-{max(w for w, _ in runs)} writes acknowledged per run)")
    print(f"SIGTERM to exit: median {statistics.median(ms):.0f} ms, max {ms[-1]:.0f} ms, "
          f"runs over 500 ms: {sum(t > 500 for t in ms)}")


if __name__ == "__main__":
    main()
