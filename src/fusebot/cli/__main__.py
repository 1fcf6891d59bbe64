"""``python -m fusebot.cli``."""

import sys

from fusebot.cli import main

sys.exit(main())
