"""``python -m erci.explain RUN_DIR``: the report of a run's causal analyses."""

import sys

from erci.explain.report import main

sys.exit(main())
