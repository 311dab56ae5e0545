"""``python -m fwds_bringup``: the ``fwds`` command. ``./fwds`` runs it so, which spares each
command the console script's entry-point lookup (about 25 ms, ``importlib.metadata``)."""

import sys

from fwds_bringup.cli import main

sys.exit(main())
