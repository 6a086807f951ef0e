"""``python -m flightsim.cli``."""

import sys

from flightsim.cli.app import main

sys.exit(main())
