"""``python -m besselnav``: the command line (:func:`besselnav.cli.main`)."""

import sys

from .cli import main

# Only when run: a tool that imports every module (Sphinx's autosummary does) must not start
# the command line with its own arguments.
if __name__ == "__main__":
    sys.exit(main())
