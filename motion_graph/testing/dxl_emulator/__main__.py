"""``python -m motion_graph.testing.dxl_emulator``: see :mod:`.cli`."""

import sys

from motion_graph.testing.dxl_emulator.cli import main

sys.exit(main())
