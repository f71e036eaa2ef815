#!/usr/bin/env bash
# The kit on a machine without pybullet, checked on this one: a fresh venv where pybullet is
# made unavailable (uv's override drops it: `pybullet ; sys_platform == 'never'`), the kit and
# its dependencies installed from wheels alone (and its test extra), then `explore-kit demo` and the notebooks' quick
# mode, all on the twin.
#
#     bash scripts/without_pybullet.sh [VENV]      # default /tmp/explore_kit_without_pybullet
#
# Run from the repository's root. Prints each step and exits non-zero at the first that fails.
set -euo pipefail
VENV=${1:-/tmp/explore_kit_without_pybullet}
rm -rf "$VENV"
python3 -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --upgrade pip uv
"$VENV/bin/python" -m pip install -q "torch==2.13.0" || echo "torch 2.13.0 not available here"
echo "pybullet ; sys_platform == 'never'" > "$VENV/no-pybullet.txt"
# The kit from wheels alone; then the test extra (rliable is an sdist only: pure Python).
"$VENV/bin/uv" pip install -q --python "$VENV/bin/python" --only-binary :all: \
    --override "$VENV/no-pybullet.txt" -e .
"$VENV/bin/uv" pip install -q --python "$VENV/bin/python" --override "$VENV/no-pybullet.txt" -e ".[test]"
if "$VENV/bin/python" -c "import pybullet" 2>/dev/null; then
    echo "pybullet is installed: the check needs it absent" >&2; exit 1
fi
echo "== pybullet is not installed"
"$VENV/bin/explore-kit" demo --episodes 2
echo "== the notebooks, quick mode"
EXPLORE_KIT_QUICK=1 "$VENV/bin/python" -m pytest -q -p no:cacheprovider notebooks/
