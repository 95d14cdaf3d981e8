"""``python -m devices.conformance`` — see ``devices.conformance.cli``."""

import sys

from devices.conformance.cli import main

if __name__ == "__main__":
    sys.exit(main())
