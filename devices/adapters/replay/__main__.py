"""``python -m devices.adapters.replay`` — see ``devices.adapters.replay.cli``."""

import sys

from devices.adapters.replay.cli import main

if __name__ == "__main__":
    sys.exit(main())
