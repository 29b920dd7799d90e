#!/usr/bin/env bash
# Sets up the Python side: builds the pyvsrehab wheel once (cp39-abi3, manylinux_2_28: one file for
# every CPython >= 3.9 on glibc >= 2.28) into target/wheels/, and a development virtual environment
# .venv with that wheel and the tools the tests, stub check, figures and notebook need.
#
# The wheel build goes through the package's own PEP 517 backend (crates/pyvsrehab/build_backend:
# zig as the linker for glibc 2.28, scipy-openblas32 as the BLAS, auditwheel repair), exactly what
# `pip install ./crates/pyvsrehab` does, and prints cargo's progress (a first build takes minutes).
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
wheels=$root/target/wheels

# System packages: pkg-config (the BLAS probe of openblas-src) and venv support for Debian's python3.
need=()
for p in pkg-config; do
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

echo "py-setup: tools in $venv (build: maturin, ziglang, scipy-openblas32; tests, figures, notebook)"
"$vpy" -m pip install --progress-bar off \
  "maturin>=1.9,<2" "ziglang>=0.13" "scipy-openblas32>=0.3.27" "patchelf>=0.17" \
  "numpy>=1.21" "matplotlib>=3.5" "pytest>=7" "hypothesis>=6" "mypy>=1.8" threadpoolctl \
  "dask[distributed]" xarray nbformat nbclient ipykernel \
  | grep -v "^Requirement already satisfied" || true

echo "py-setup: building the wheel (cargo's progress follows; a first build takes several minutes)"
t0=$(date +%s)
mkdir -p "$wheels"
rm -f "$wheels"/pyvsrehab-*.whl
# -v shows maturin's and cargo's output; the build environment is .venv (no isolation: the build
# tools above are already there, nothing is downloaded again).
"$vpy" -m pip wheel -v --no-deps --no-build-isolation ./crates/pyvsrehab -w "$wheels" 2>&1 \
  | grep -E --line-buffered "Compiling|Finished|Built wheel|maturin|📦|🖨|✏|warning|error|Error" || true
whl=$(ls "$wheels"/pyvsrehab-*.whl 2>/dev/null | head -1)
[ -n "$whl" ] || { echo "py-setup: the wheel build failed (rerun: $vpy -m pip wheel -v --no-deps --no-build-isolation ./crates/pyvsrehab)" >&2; exit 1; }
echo "py-setup: built $(basename "$whl") ($(du -k "$whl" | cut -f1) kB) in $(( $(date +%s) - t0 )) s"
"$vpy" -m pip install --force-reinstall --no-deps "$whl" | grep -v "^Processing" || true
"$vpy" -c 'import pyvsrehab, sys; print(f"py-setup: pyvsrehab {pyvsrehab.__version__} in {sys.prefix}")'
