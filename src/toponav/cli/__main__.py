"""``python -m toponav.cli``."""

import sys

from toponav.cli import main

sys.exit(main())
