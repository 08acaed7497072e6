"""``python -m scenarios`` is the ``pptc`` command line."""

import sys

from scenarios.cli import main

sys.exit(main())
