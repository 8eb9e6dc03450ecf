"""`python -m hilstation` runs the CLI."""

import sys

from hilstation.cli.main import main

if __name__ == "__main__":  # also when a worker process of the tuner imports this module
    sys.exit(main())
