"""``python -m aepilco_sym`` is the ``aepilco`` command (cli/)."""

import sys

from .cli import main

sys.exit(main())
