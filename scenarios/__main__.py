"""``python -m scenarios`` is the ``pptc`` command line."""

import sys

from scenarios.entry import main

sys.exit(main())
