"""``python -m surrogate_cal.cli``: the same as the ``surrogate-cal`` command."""

import sys

from surrogate_cal.cli import main

sys.exit(main())
