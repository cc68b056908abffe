"""``python -m robodyn``: the ``robodyn`` command (see :mod:`robodyn.cli`)."""

import sys

from robodyn.cli import main

if __name__ == "__main__":
    sys.exit(main())
