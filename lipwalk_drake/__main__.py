"""``python -m lipwalk_drake`` is the ``lipwalk`` command."""

import sys

from lipwalk_drake.cli import main

sys.exit(main())
