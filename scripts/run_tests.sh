#!/usr/bin/env bash
# The test suite: lint, type check, then pytest. Called by `./dev test`.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
echo "== ruff"
ruff check motion_graph test scripts examples setup.py
echo "== mypy"
mypy
echo "== pytest"
# Everything is installed by ./dev setup: a test that would skip for a missing piece fails.
export MOTION_GRAPH_REQUIRE_ALL=1
pytest "$@"
