"""``python -m gvdn`` runs the command line."""

import sys

from gvdn.cli import main

sys.exit(main())
