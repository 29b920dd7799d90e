#!/usr/bin/env bash
# Runs the Python tests of pyvsrehab against the built wheel (target/wheels/, made by py-setup.sh,
# which runs first when the wheel or .venv is missing):
#
# 1. in .venv (the development environment: matplotlib, mypy, ...): the stub check (mypy.stubtest:
#    the .pyi stubs agree with the compiled module) and the whole pytest suite;
# 2. in a fresh virtual environment for each of the oldest and the newest CPython (default 3.9 and
#    3.13; the one abi3 wheel serves both): `pip install` of the wheel, which brings numpy, plus
#    pytest and hypothesis only, then the suite (tests needing matplotlib or the optional packages
#    skip themselves there: the wheel must work without them).
#
# Environment: VENV (default .venv); PYTEST_ARGS are passed to pytest; PY_VERSIONS (default
# "3.9 3.13", empty to skip step 2). An interpreter is looked for as pythonX.Y on PATH, then in
# pyenv's versions; if neither has it, `uv` (from PyPI) installs it.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
venv=${VENV:-$root/.venv}
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1
whl=$(ls "$root"/target/wheels/pyvsrehab-*.whl 2>/dev/null | head -1 || true)
if [ -z "$whl" ] || [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import pyvsrehab, pytest, hypothesis, mypy, dask.distributed, nbclient' >/dev/null 2>&1; then
  bash scripts/py-setup.sh
  whl=$(ls "$root"/target/wheels/pyvsrehab-*.whl | head -1)
fi
vpy="$venv/bin/python"
export MPLBACKEND=Agg
echo "py-test: stubtest"
"$vpy" -m mypy.stubtest pyvsrehab --allowlist crates/pyvsrehab/stubtest-allowlist.txt
echo "py-test: pytest in $venv ($("$vpy" -V))"
# shellcheck disable=SC2086
"$vpy" -m pytest -q crates/pyvsrehab/tests ${PYTEST_ARGS:-}

find_python() { # X.Y -> path of an interpreter of that version
  local v=$1 p
  for p in "python$v" "$HOME"/.pyenv/versions/"$v".*/bin/python"$v"; do
    if command -v "$p" >/dev/null 2>&1 && "$p" -c 'import ensurepip' >/dev/null 2>&1; then
      command -v "$p"
      return
    fi
  done
  "$vpy" -m pip install -q --progress-bar off uv >/dev/null
  "$venv/bin/uv" python install "$v" >/dev/null 2>&1 && "$venv/bin/uv" python find "$v"
}

for v in ${PY_VERSIONS-3.9 3.13}; do
  base=$(find_python "$v") || { echo "py-test: no CPython $v found or installable" >&2; exit 1; }
  fresh=$root/target/py-venvs/$v
  echo "py-test: fresh venv $fresh ($("$base" -V)): pip install $(basename "$whl") pytest hypothesis"
  rm -rf "$fresh"
  "$base" -m venv "$fresh"
  "$fresh/bin/python" -m pip install -q --progress-bar off "$whl" "pytest>=7" "hypothesis>=6"
  "$fresh/bin/python" -m pip list --format=freeze | tr '\n' ' '; echo
  # shellcheck disable=SC2086
  (cd "$root" && "$fresh/bin/python" -m pytest -q -p no:cacheprovider crates/pyvsrehab/tests ${PYTEST_ARGS:-})
done
