"""Elastic link kernel vs STREAM triad bandwidth (same as ``impactdem bench``).

Usage: python benchmarks/bench_links.py [n_links] [repeat]
"""

import sys

from impactdem.bench import run_benchmarks

if __name__ == "__main__":
    args = [int(a) for a in sys.argv[1:3]]
    result = run_benchmarks(*args)
    sys.exit(0 if result["floor_met"] else 1)
