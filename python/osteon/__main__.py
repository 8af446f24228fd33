"""`python -m osteon ...` runs the osteon command line (the same code as the binary)."""

import sys

from ._osteon import cli_main

if __name__ == "__main__":
    sys.exit(cli_main(["osteon", *sys.argv[1:]]))
