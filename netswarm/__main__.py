"""``python -m netswarm ...`` is ``netswarm ...``: the same command line, where the script is not on PATH."""

import sys

from netswarm.cli import main

sys.exit(main())
