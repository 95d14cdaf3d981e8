"""``python -m devices.sim`` — see ``devices.sim.cli``."""

import sys

from devices.sim.cli import main

if __name__ == "__main__":
    sys.exit(main())
