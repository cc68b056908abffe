"""``python -m robodyn.cli``."""

import sys

from robodyn.cli import main

sys.exit(main())
