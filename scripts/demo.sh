#!/usr/bin/env bash
# The main job: set up (system packages), build, and run `vsrehab demo` — the papers' tables from the
# project's own models.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo build --release --bin vsrehab
./target/release/vsrehab demo
