"""``python -m sumo_hov`` is ``sumo-hov``."""

import sys

from sumo_hov.cli.app import main

sys.exit(main())
