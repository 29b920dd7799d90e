#!/usr/bin/env bash
# Sets up the Python side: a virtual environment in .venv with the pyvsrehab wheel
# (`pip install ./crates/pyvsrehab`, built by maturin and made self-contained by its auditwheel
# repair) and the tools the tests and figures need (numpy, matplotlib, pytest, hypothesis, mypy).
# Idempotent and non-interactive; a rebuild reuses the cargo target dir (default target/py, apart
# from the plain `cargo` builds so the two never wait on each other's lock).
#
# Environment: PYTHON (default python3), VENV (default .venv), CARGO_TARGET_DIR (default target/py).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
py=${PYTHON:-python3}
venv=${VENV:-$root/.venv}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$root/target/py}
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1

# System packages: the BLAS the wheel is built against, and venv support for Debian's python3.
need=()
for p in libopenblas-dev libgfortran-12-dev pkg-config; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need+=("$p")
done
if ! "$py" -c 'import ensurepip, venv' >/dev/null 2>&1; then
  need+=("python3-venv")
fi
if [ ${#need[@]} -gt 0 ] && command -v apt-get >/dev/null; then
  echo "py-setup: installing system packages: ${need[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${need[@]}" >/dev/null
fi

if [ ! -x "$venv/bin/python" ]; then
  echo "py-setup: creating $venv"
  "$py" -m venv "$venv"
fi
vpy="$venv/bin/python"

# Tools (quiet, and a no-op when already there).
"$vpy" -m pip install -q "numpy>=1.21" "matplotlib>=3.5" "pytest>=7" "hypothesis>=6" "mypy>=1.8" auditwheel

echo "py-setup: building and installing the wheel (pip install ./crates/pyvsrehab)"
t0=$(date +%s)
"$vpy" -m pip install -q --force-reinstall --no-deps ./crates/pyvsrehab
echo "py-setup: wheel installed in $(( $(date +%s) - t0 )) s"
"$vpy" -c 'import pyvsrehab, sys; print(f"py-setup: pyvsrehab {pyvsrehab.__version__} in {sys.prefix}")'
