"""``python -m cosim`` runs the ``armcosim`` command line."""
import sys

from .cli import main

sys.exit(main())
