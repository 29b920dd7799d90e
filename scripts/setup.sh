#!/usr/bin/env bash
# Installs what building vsrehab needs beyond the Rust toolchain: Debian's OpenBLAS (Clarabel's PSD
# cones need BLAS/LAPACK) and the gfortran runtime it links against. Idempotent; quiet when done.
set -euo pipefail
pkgs=(libopenblas-dev libgfortran-12-dev pkg-config)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing system packages: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi
command -v cargo >/dev/null || { echo "setup: cargo not found: install the Rust toolchain (rustup) first" >&2; exit 1; }
