"""``python -m tongue_ti.cli``: the ``tongue-ti`` command."""
import sys

from . import main

sys.exit(main())
