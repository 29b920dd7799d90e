#!/usr/bin/env bash
# `cargo check` of every crate of the workspace for macOS and Windows, from this Linux host
# (docs/build.md, "Other platforms"). Nothing is linked or run: it proves the Linux-only code
# (clock_nanosleep, SCHED_FIFO, mlockall, poll, the simulator's pty, umask) is gated and that the
# portable fallbacks compile. Not part of scripts/test.sh (CI time); run it before a release or
# after touching `crates/*/src/platform*`.
#
# linarm-app's bundled SQLite is C, compiled by libsqlite3-sys's build script with the target's C
# compiler, which this host does not have (Apple's clang and SDK; MSVC's cl.exe and lib.exe). Zig
# (the `ziglang` wheel from PyPI, already in .venv for the wheel build) stands in: `zig cc` with
# its own macOS and MinGW libc headers compiles sqlite3.c, `zig ar` / `zig lib` archive it. Only
# the object files' existence matters to `cargo check`; nothing is linked.
#
# Usage: bash scripts/cross-check.sh [TARGET...]   (default: both targets below)
# Environment: ZIG_PYTHON, a Python with `ziglang` (default .venv/bin/python; installed into a
# temporary venv when missing).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(x86_64-apple-darwin x86_64-pc-windows-msvc)
fi
installed=$(rustup target list --installed)
for t in "${targets[@]}"; do
    grep -qx "$t" <<<"$installed" || rustup target add "$t"
done

tools=$(mktemp -d)
trap 'rm -rf "$tools"' EXIT
zpy=${ZIG_PYTHON:-$root/.venv/bin/python}
if ! "$zpy" -c 'import ziglang' >/dev/null 2>&1; then
    echo "cross-check: installing ziglang into a temporary venv"
    python3 -m venv "$tools/venv"
    "$tools/venv/bin/pip" install -q "ziglang>=0.13"
    zpy=$tools/venv/bin/python
fi
# cc-rs passes clang's --target spelling (x86_64-apple-macosx, x86_64-pc-windows-msvc), which zig
# does not parse: the wrappers drop it and name zig's own target.
wrapper() { # name zig-target
    cat >"$tools/$1" <<EOF
#!/usr/bin/env bash
args=()
for a in "\$@"; do
    case "\$a" in --target=*|-mmacosx-version-min=*) ;; *) args+=("\$a") ;; esac
done
exec "$zpy" -m ziglang cc -target $2 "\${args[@]}"
EOF
    chmod +x "$tools/$1"
}
wrapper cc-macos x86_64-macos
wrapper cc-windows x86_64-windows-gnu
printf '#!/bin/sh\nexec "%s" -m ziglang ar "$@"\n' "$zpy" >"$tools/ar"
printf '#!/bin/sh\nexec "%s" -m ziglang lib "$@"\n' "$zpy" >"$tools/lib"
chmod +x "$tools/ar" "$tools/lib"
export CC_x86_64_apple_darwin=$tools/cc-macos AR_x86_64_apple_darwin=$tools/ar
export CC_x86_64_pc_windows_msvc=$tools/cc-windows AR_x86_64_pc_windows_msvc=$tools/lib

for t in "${targets[@]}"; do
    echo "== $t"
    # -j 1: the build machines are shared (2 cores). --workspace: every crate, the CLIs' binaries,
    # the app and the Python bindings included (the firmware image is not a workspace member).
    cargo check -j 1 --target "$t" --workspace
done
echo "cross-check: ok (${targets[*]})"
