"""``python -m diagrams``: see :mod:`diagrams.cli`."""

import sys

try:  # importing Drake takes seconds: a Ctrl-C then is an interruption like any other
    from diagrams.cli import main
except KeyboardInterrupt:
    print("interrupted: no result was written", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
