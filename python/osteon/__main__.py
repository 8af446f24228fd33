"""`python -m osteon ...` and the `osteon` console script run the osteon command line
(the same code as the binary)."""

import os
import sys

from ._osteon import cli_main


def main() -> int:
    """The command line on ``sys.argv``; returns its exit code."""
    # `osteon dataset --scheduler ...` hands over to this very interpreter.
    os.environ.setdefault("OSTEON_PYTHON", sys.executable)
    return cli_main(["osteon", *sys.argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
