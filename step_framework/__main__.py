"""``python -m step_framework`` is ``step-run``."""

import sys

from .cli import main

sys.exit(main())
