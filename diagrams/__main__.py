"""``python -m diagrams``: see :mod:`diagrams.cli`."""

import sys

from diagrams.cli import main

sys.exit(main())
