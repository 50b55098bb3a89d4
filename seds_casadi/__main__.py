"""``python -m seds_casadi``: the ``seds-casadi`` command line (:func:`seds_casadi.app.cli.main`)."""

import sys

from seds_casadi.app.cli import main

if __name__ == "__main__":
    sys.exit(main())
