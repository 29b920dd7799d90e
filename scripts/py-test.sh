#!/usr/bin/env bash
# Runs the Python tests of pyvsrehab (pytest on crates/pyvsrehab/tests) and the stub check
# (mypy.stubtest: the .pyi stubs agree with the compiled module). Sets up .venv first if needed.
#
# Environment: VENV (default .venv); PYTEST_ARGS are passed to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
venv=${VENV:-$root/.venv}
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import pyvsrehab, pytest, hypothesis, mypy' >/dev/null 2>&1; then
  bash scripts/py-setup.sh
fi
vpy="$venv/bin/python"
export MPLBACKEND=Agg
echo "py-test: stubtest"
"$vpy" -m mypy.stubtest pyvsrehab --allowlist crates/pyvsrehab/stubtest-allowlist.txt
echo "py-test: pytest"
# shellcheck disable=SC2086
"$vpy" -m pytest -q crates/pyvsrehab/tests ${PYTEST_ARGS:-}
