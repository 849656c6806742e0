"""`python -m sim [flags]`: the same as `offboard sim [flags]`."""

import sys

from offboard.cli import main

if __name__ == "__main__":
    sys.exit(main(["sim", *sys.argv[1:]]))
