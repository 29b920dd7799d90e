#!/usr/bin/env bash
# Every test: set up (system packages), the whole Rust workspace's tests (unit, integration, property,
# doc tests; the default members, which never need Python), then the Python wheel's tests and stub
# check (building the wheel into .venv first if needed).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo test
bash scripts/py-test.sh
