#!/usr/bin/env bash
# Static checks (issue 12): ruff lint on the whole tree, ruff format on the files already formatted (FORMATTED
# below; grow the list, or check the whole tree once it has been formatted in one go), mypy on the ROS-free
# library (scope and exceptions in pyproject.toml), and the import layers (import-linter contract in
# pyproject.toml). Exit status: non-zero when any check fails; every check runs and reports.
set -uo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
[ -x "$BIN/ruff" ] || BIN="$(dirname "$(command -v ruff || echo /usr/bin/ruff)")"
FORMATTED=(
  bearing_sim_ros/io/wire.py
  bearing_sim_ros/nodes/config_files.py
  bearing_sim_ros/workflows/__init__.py
  bearing_sim_ros/workflows/paper_study.py
  test/test_layers.py
)
status=0
run() {
  echo "== $*"
  "$@" || status=1
}
run "$BIN/ruff" check --output-format concise .
run "$BIN/ruff" format --check "${FORMATTED[@]}"
run "$BIN/mypy"
run "$BIN/lint-imports"
if [ "$status" -ne 0 ]; then
  echo "lint: some checks failed (above)" >&2
fi
exit "$status"
