"""``python -m vlmpc`` (and ``torchrun ... -m vlmpc train``): the `vlmpc` command."""

import sys

from vlmpc.cli import main

if __name__ == "__main__":
    sys.exit(main())
