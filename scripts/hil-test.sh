#!/usr/bin/env bash
# Hardware in the loop: builds the firmware images (installing the Rust target, llvm-tools and
# qemu-system-arm if missing), checks the firmware workspace's formatting and lints, then runs
# crates/linarm-app/tests/hil_qemu.rs against the QEMU image (one test at a time: each starts its
# own QEMU, and the machine has two cores).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/firmware.sh build
(cd firmware && cargo fmt --all --check)
(cd firmware && cargo clippy --release --locked -p linarm-qemu -- -D warnings)
(cd firmware && cargo clippy --release --locked -p linarm-due -- -D warnings)
LINARM_HIL_TEST=1 cargo test -p linarm-app --test hil_qemu -- --test-threads=1
