"""``python -m pusupu.sweep SPEC.toml [--workers N | --scheduler ADDR] [--out DIR]``."""

import sys

from .command import main

if __name__ == "__main__":
    sys.exit(main())
