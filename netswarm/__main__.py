"""``python -m netswarm ...`` is ``netswarm ...``: the same command line, for environments without the script."""

import sys

from netswarm.cli import main

sys.exit(main())
