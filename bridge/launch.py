"""`python -m bridge.launch`: the launcher's command line, a thin entry into sil/launch.py."""

import sys

from sil.launch import main

if __name__ == "__main__":
    sys.exit(main())
