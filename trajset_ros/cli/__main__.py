"""``python -m trajset_ros.cli``: the ``trajset`` command line."""

import sys

from trajset_ros.cli.main import main

sys.exit(main())
