"""``python -m devices.adapters.template`` — see ``devices.adapters.template.cli``."""

import sys

from devices.adapters.template.cli import main

if __name__ == "__main__":
    sys.exit(main())
