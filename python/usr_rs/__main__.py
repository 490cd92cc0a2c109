"""``python -m usr_rs`` is the ``usr-rs`` command line (same arguments, same exit status)."""

import sys

from usr_rs.cli import main

sys.exit(main())
