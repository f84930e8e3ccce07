"""`python -m analysis.plots RUN_DIR`: draw a finished run folder's figures again (sil/plots.py)."""

import sys

from sil.plots import main

if __name__ == "__main__":
    sys.exit(main())
