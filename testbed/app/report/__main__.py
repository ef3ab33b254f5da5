"""``python -m testbed.app.report``: the same as ``hybridslam-report``."""

import sys

from . import main

sys.exit(main())
