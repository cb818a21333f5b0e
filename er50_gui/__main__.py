"""``python -m er50_gui [options]``: the window, with its command-line options."""

import sys

from er50_gui.app import run

sys.exit(run(sys.argv[1:]))
