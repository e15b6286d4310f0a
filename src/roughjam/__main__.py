"""``python -m roughjam`` is the ``roughjam`` command."""
import sys

from .cli import main

sys.exit(main())
