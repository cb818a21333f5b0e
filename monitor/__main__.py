import sys

from monitor.server import main

sys.exit(main())
