"""``python -m growshell``."""

import sys

from growshell.cli.main import main

sys.exit(main())
