#!/usr/bin/env bash
# Builds the Python API reference of pyvsrehab with pdoc (from PyPI) into target/doc-py/: the
# module's docstrings and the signatures and types of its stubs (_pyvsrehab.pyi). Any warning pdoc
# prints (an unresolvable annotation or link, a docstring it cannot parse) fails the build.
#
# Open target/doc-py/pyvsrehab.html afterwards. Environment: VENV (default .venv; set up by
# scripts/py-setup.sh if it lacks the wheel).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
venv=${VENV:-$root/.venv}
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import pyvsrehab' >/dev/null 2>&1; then
  bash scripts/py-setup.sh
fi
vpy="$venv/bin/python"
if ! "$vpy" -c 'import pdoc' >/dev/null 2>&1; then
  "$vpy" -m pip install --disable-pip-version-check -q 'pdoc>=14,<17'
fi
out=$root/target/doc-py
rm -rf "$out"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
MPLBACKEND=Agg "$vpy" -m pdoc --docformat markdown -o "$out" pyvsrehab 2>"$log" || { cat "$log" >&2; exit 1; }
if grep -qi 'warn' "$log"; then
  echo "api-docs: pdoc warned:" >&2
  cat "$log" >&2
  exit 1
fi
test -s "$out/pyvsrehab.html"
echo "api-docs: $out/pyvsrehab.html"
