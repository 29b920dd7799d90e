#!/usr/bin/env bash
# `cargo check` of the crates that build for macOS and Windows, from this Linux host
# (docs/build.md, "Other platforms"). Nothing is linked or run: it proves the Linux-only code
# (clock_nanosleep, SCHED_FIFO, mlockall, poll, the simulator's pty) is gated and that the
# portable fallbacks compile. Not part of scripts/test.sh (CI time); run it before a release or
# after touching `crates/*/src/platform*`.
#
# Left out (docs/build.md, "Other platforms"): `linarm-app`, whose bundled SQLite is compiled by
# libsqlite3-sys's build script with the target's C toolchain (MSVC's lib.exe, a macOS SDK), which
# this host does not have; `robot-kin` (checks for Windows), `vsrehab` and `pyvsrehab`, not yet
# verified for both targets.
#
# Usage: bash scripts/cross-check.sh [TARGET...]   (default: both targets below)
set -euo pipefail
cd "$(dirname "$0")/.."
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(x86_64-apple-darwin x86_64-pc-windows-msvc)
fi
installed=$(rustup target list --installed)
for t in "${targets[@]}"; do
    grep -qx "$t" <<<"$installed" || rustup target add "$t"
done
for t in "${targets[@]}"; do
    echo "== $t"
    # -j 1: the build machines are shared (2 cores).
    cargo check -j 1 --target "$t" -p vsm-core -p rehab-core -p linarm-proto -p linarm-fw -p linarm-ctl
done
