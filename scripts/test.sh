#!/usr/bin/env bash
# Every test: set up (system packages; headless Chromium and chromedriver for the browser test of
# `linarm serve`), the whole Rust workspace's tests (unit, integration, property, doc tests, the
# browser test; the default members, which never need Python), the no_std build of the wire crate for the
# firmware's target, the Rust API docs (warnings as errors), then the Python wheel's tests and stub
# check (building the wheel into .venv first if needed) and the Python API reference.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/browser-setup.sh
# Every dependency's licence is one deny.toml allows (offline; advisories: docs/build.md).
bash scripts/licenses.sh
# Every Markdown link resolves inside the repository; nothing refers to a path outside it.
bash scripts/check-links.sh
# The browser test must run here (a missing chromedriver fails it instead of skipping it).
LINARM_BROWSER_TEST=1 cargo test
# The wire crate is no_std for the firmware: it must build for the Cortex-M3 without std.
rustup target list --installed | grep -qx thumbv7m-none-eabi || rustup target add thumbv7m-none-eabi
cargo build -q -p linarm-proto --no-default-features --target thumbv7m-none-eabi
# LINarm's springs (vsm-core without `std`) and the firmware core (linarm-fw) are no_std too.
cargo build -q -p vsm-core --no-default-features --target thumbv7m-none-eabi
# linarm-fw: no allocation; it must build for the Cortex-M3.
cargo build -q -p linarm-fw --target thumbv7m-none-eabi
# The Rust API reference: every public item documented, every intra-doc link resolved (warnings
# are errors). The Python bindings need Python to build; their reference is scripts/api-docs.sh.
RUSTDOCFLAGS="-D warnings" cargo doc -q --no-deps --workspace --exclude pyvsrehab
# Hardware in the loop: the firmware images (firmware/), then the host against the QEMU image.
bash scripts/hil-test.sh
bash scripts/py-test.sh
# The Python API reference (pdoc over the module and its stubs), warnings are errors.
bash scripts/api-docs.sh
