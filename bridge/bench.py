"""`python -m bridge.bench`: the benchmark's command line, a thin entry into analysis/bench.py."""

import sys

from analysis.bench import main

if __name__ == "__main__":
    sys.exit(main())
