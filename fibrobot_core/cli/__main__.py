"""``python -m fibrobot_core.cli``: the headless commands."""

import sys

from fibrobot_core.cli import main

if __name__ == "__main__":  # importing this module (the headless check imports them all) runs nothing
    sys.exit(main())
