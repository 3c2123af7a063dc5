"""``python -m aepilco_sym`` is the ``aepilco`` command (cli.py)."""

import sys

from .cli import main

sys.exit(main())
