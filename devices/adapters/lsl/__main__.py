"""``python -m devices.adapters.lsl`` — see ``devices.adapters.lsl.cli``."""

import sys

from devices.adapters.lsl.cli import main

if __name__ == "__main__":
    sys.exit(main())
