"""``python -m er50_gui [options]``: the window, with its command-line options.

The same as ``python main.py window [options]``: one parser, and a bad option is
one line and exit 2 as on every command.
"""

import sys

from main import main

sys.exit(main(["window", *sys.argv[1:]]))
