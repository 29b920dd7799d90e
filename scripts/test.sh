#!/usr/bin/env bash
# Every test: set up (system packages), then the whole Rust workspace's tests (unit, integration,
# property, doc tests; the default members, which never need Python).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo test
