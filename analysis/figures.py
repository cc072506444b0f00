"""The paper's figures and the message-loss study's, drawn from sweep stores: ``netswarm figures`` as a
script (the code is :mod:`netswarm.analysis.figures`)::

    python analysis/figures.py out/figs --out docs/figures
"""

from __future__ import annotations

import sys

from netswarm.analysis.figures import main

if __name__ == "__main__":
    sys.exit(main())
