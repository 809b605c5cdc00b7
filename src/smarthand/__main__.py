"""``python -m smarthand`` runs the command-line interface."""

import sys

from smarthand.cli.main import main

sys.exit(main())
