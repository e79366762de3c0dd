"""``python -m sumo_hov`` is ``sumo-hov``."""

import sys

from sumo_hov.cli import main

sys.exit(main())
