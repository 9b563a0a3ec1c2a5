#!/usr/bin/env bash
# Static checks (issue 12): ruff lint and ruff format on the whole tree, mypy on the ROS-free library (scope and
# the modules whose findings are not fixed yet in pyproject.toml), and the import layers (import-linter contracts
# in pyproject.toml). .ci/run runs it before the tests. Exit status: non-zero when any check fails; every check runs and reports.
set -uo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
[ -x "$BIN/ruff" ] || BIN="$(dirname "$(command -v ruff || echo /usr/bin/ruff)")"
status=0
run() {
  echo "== $*"
  "$@" || status=1
}
run "$BIN/ruff" check --output-format concise .
run "$BIN/ruff" format --check .
run "$BIN/mypy"
run "$BIN/lint-imports"
if [ "$status" -ne 0 ]; then
  echo "lint: some checks failed (above)" >&2
fi
exit "$status"
