#!/usr/bin/env bash
# The firmware images (firmware/, its own Cargo workspace for thumbv7m-none-eabi).
#
#   bash scripts/firmware.sh build     installs what it needs (the Rust target, llvm-tools for
#                                      objcopy/size, qemu-system-arm) and writes
#                                      target/firmware/linarm-qemu.elf, target/firmware/linarm-due.elf
#                                      and target/firmware/linarm-due.bin
#   bash scripts/firmware.sh qemu      starts the QEMU device (lm3s6965evb, the firmware core and the
#                                      simulated plant in the image); the first line of stdout is its
#                                      pty, e.g. /dev/pts/3; runs until killed (SIGTERM/SIGINT stop QEMU)
#                                      Then: linarm run --port /dev/pts/3
#   bash scripts/firmware.sh size      flash/RAM of both images (llvm-size)
#   bash scripts/firmware.sh measure   the loop-timing build under `-icount` (firmware/README.md)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
OUT=$ROOT/target/firmware
BUILD=$ROOT/target/firmware-build/thumbv7m-none-eabi/release
TARGET=thumbv7m-none-eabi

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

llvm_bin() {
    local host
    host=$(rustc -vV | sed -n 's/^host: //p')
    echo "$(rustc --print sysroot)/lib/rustlib/$host/bin/$1"
}

need_tools() {
    rustup target list --installed | grep -qx "$TARGET" || rustup target add "$TARGET"
    [ -x "$(llvm_bin llvm-objcopy)" ] || rustup component add llvm-tools
}

need_qemu() {
    if ! command -v qemu-system-arm >/dev/null; then
        as_root apt-get update -qq
        as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends qemu-system-arm
    fi
}

build() {
    need_tools
    need_qemu
    # One cargo run per board: built together, the Due's PAC would switch cortex-m-rt's `device`
    # feature on for the QEMU image too (features are unified), which then wants a device.x.
    (cd firmware && cargo build --release --locked -p linarm-qemu && cargo build --release --locked -p linarm-due)
    mkdir -p "$OUT"
    cp "$BUILD/linarm-qemu" "$OUT/linarm-qemu.elf"
    cp "$BUILD/linarm-due" "$OUT/linarm-due.elf"
    "$(llvm_bin llvm-objcopy)" -O binary "$OUT/linarm-due.elf" "$OUT/linarm-due.bin"
    echo "wrote $OUT/linarm-qemu.elf, $OUT/linarm-due.elf, $OUT/linarm-due.bin" >&2
}

size() {
    "$(llvm_bin llvm-size)" "$OUT/linarm-qemu.elf" "$OUT/linarm-due.elf"
}

# Starts QEMU on $1 (an ELF) with extra arguments $2..; prints the pty on stdout's first line;
# waits for QEMU, which a SIGTERM/SIGINT to this script stops.
run_qemu() {
    local elf=$1
    shift
    need_qemu
    [ -f "$elf" ] || { echo "no $elf: run 'bash scripts/firmware.sh build' first" >&2; exit 1; }
    local log
    log=$(mktemp)
    # The emulated MCU is a separate processor on real hardware: never descheduled by the host
    # program. Where allowed (root, or CAP_SYS_NICE), QEMU runs SCHED_FIFO at priority 90, above
    # `linarm run`'s 80; it sleeps in the guest's WFI between ticks, so it takes little CPU.
    # LINARM_QEMU_RT=0 runs it at normal priority.
    local rt=()
    if [ "${LINARM_QEMU_RT:-1}" = 1 ] && chrt -f 90 true 2>/dev/null; then
        rt=(chrt -f 90)
    fi
    # A per-boot random seed (boot id, e-stop challenges) at the SRAM words qemu/memory.x reserves.
    local seed
    seed=$(od -An -N8 -tx8 /dev/urandom | tr -d ' ')
    "${rt[@]}" qemu-system-arm -machine lm3s6965evb -cpu cortex-m3 -nographic -monitor none \
        -serial pty -device "loader,addr=0x2000FFF0,data=0x$seed,data-len=8" "$@" \
        -kernel "$elf" >"$log" 2>&1 &
    local pid=$!
    trap 'kill "$pid" 2>/dev/null; wait "$pid" 2>/dev/null; rm -f "$log"; exit 0' TERM INT
    local pty="" i
    for i in $(seq 1 100); do
        pty=$(grep -o '/dev/pts/[0-9]*' "$log" | head -1 || true)
        [ -n "$pty" ] && break
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.05
    done
    if [ -z "$pty" ]; then
        cat "$log" >&2
        kill "$pid" 2>/dev/null || true
        rm -f "$log"
        echo "QEMU did not report its pty" >&2
        exit 1
    fi
    echo "$pty"
    # QEMU's own messages (and the measurement build's semihosting output) go to stderr.
    tail -n +1 -f --pid="$pid" "$log" | grep -v '^char device redirected' >&2 &
    wait "$pid" || true
    rm -f "$log"
}

case "${1:-}" in
    build) build ;;
    size) size ;;
    qemu) run_qemu "$OUT/linarm-qemu.elf" ;;
    measure)
        need_tools
        (cd firmware && cargo build --release --locked -p linarm-qemu --features measure)
        mkdir -p "$OUT"
        cp "$BUILD/linarm-qemu" "$OUT/linarm-qemu-measure.elf"
        # -icount only for this measurement (it makes the real-time behaviour worse): every
        # instruction advances the virtual clock by 2^shift ns, so SysTick counts are instructions.
        run_qemu "$OUT/linarm-qemu-measure.elf" -icount "shift=${ICOUNT_SHIFT:-1},align=off,sleep=on" \
            -semihosting-config enable=on,target=native
        ;;
    *)
        echo "usage: bash scripts/firmware.sh build|qemu|size|measure" >&2
        exit 2
        ;;
esac
