#!/usr/bin/env bash
# The main job, from a fresh clone: set up (system packages, Rust build, a Python virtual environment
# with the pyvsrehab wheel), then run the demo — the `vsrehab demo` tables, the papers' figures redrawn
# by `python -m pyvsrehab figures`, and a short simulated LINarm exercise — and say where the outputs are.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${VSREHAB_OUT:-$PWD/out}
mkdir -p "$out"

bash scripts/setup.sh
echo "demo: building the Rust binaries (release)"
cargo build --release --bin vsrehab --bin linarm

echo
./target/release/vsrehab demo | tee "$out/demo.txt"

echo
bash scripts/py-setup.sh
echo "demo: redrawing the papers' figures"
MPLBACKEND=Agg .venv/bin/python -m pyvsrehab figures --out "$out/figures"

echo
echo "demo: a short LINarm exercise (3 assistive reaching reps) on the simulated device over a pseudo-terminal"
./target/release/linarm run --reps 3 --mode assistive --log "$out/linarm-session.csv"

echo
echo "demo: outputs"
echo "  tables:      $out/demo.txt"
echo "  figures:     $out/figures/ (index: figures/index.md)"
echo "  LINarm log:  $out/linarm-session.csv"
echo
echo "demo: the LINarm therapy app in the browser (embedded simulator; Ctrl-C stops it):"
echo "  ./target/release/linarm serve --data $out/linarm-data"
echo "  then open http://127.0.0.1:8080/therapist (therapist) and http://127.0.0.1:8080/ (patient's game)"
