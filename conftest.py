"""pytest set-up for the whole repository: notebooks run in quick mode, with no viewer."""

import os

# nbval's kernels inherit this process's environment.
os.environ.setdefault("EXPLORE_KIT_QUICK", "1")
os.environ.setdefault("EXPLORE_KIT_NO_VIEWER", "1")
