#!/usr/bin/env bash
# Every package in the dependency graph (all targets and features of the workspace, build and dev
# dependencies included) must be licensed under a licence of deny.toml's `allow` list: an SPDX
# expression passes when some choice of its OR branches uses allowed licences only. Offline (reads
# `cargo metadata`); cargo-deny, where installed, runs on the same deny.toml as well.
set -euo pipefail
cd "$(dirname "$0")/.."
meta="$(mktemp)"
trap 'rm -f "$meta"' EXIT
cargo metadata --format-version 1 --locked --all-features >"$meta"
python3 - "$meta" deny.toml <<'PY'
import json, re, sys, tomllib

meta = json.load(open(sys.argv[1]))
allow = set(tomllib.load(open(sys.argv[2], "rb"))["licenses"]["allow"])
workspace = set(meta["workspace_members"])

def tokens(expr):
    expr = expr.replace("/", " OR ")  # old crates.io style "MIT/Apache-2.0"
    return re.findall(r"\(|\)|[A-Za-z0-9.+-]+", expr)

def parse(ts):
    """Returns whether the expression in tokens `ts` can be satisfied with allowed licences."""
    pos = 0

    def primary():
        nonlocal pos
        if ts[pos] == "(":
            pos += 1
            v = disj()
            pos += 1  # ')'
            return v
        lic = ts[pos]
        pos += 1
        if pos < len(ts) and ts[pos] == "WITH":
            lic = f"{lic} WITH {ts[pos + 1]}"
            pos += 2
        return lic in allow

    def conj():
        nonlocal pos
        v = primary()
        while pos < len(ts) and ts[pos] == "AND":
            pos += 1
            v = primary() and v
        return v

    def disj():
        nonlocal pos
        v = conj()
        while pos < len(ts) and ts[pos] == "OR":
            pos += 1
            v = conj() or v
        return v

    v = disj()
    if pos != len(ts):
        raise ValueError("trailing tokens")
    return v

bad = []
for p in meta["packages"]:
    if p["id"] in workspace:
        continue
    lic = p.get("license")
    if not lic:
        bad.append(f"{p['name']} {p['version']}: no SPDX licence (license-file {p.get('license_file')})")
        continue
    try:
        ok = parse(tokens(lic))
    except (IndexError, ValueError):
        ok = False
    if not ok:
        bad.append(f"{p['name']} {p['version']}: {lic}")
n = len(meta["packages"]) - len(workspace)
if bad:
    print("licenses: not allowed by deny.toml:", *bad, sep="\n  ", file=sys.stderr)
    sys.exit(1)
print(f"licenses: {n} dependency packages, every licence allowed by deny.toml")
PY
if command -v cargo-deny >/dev/null; then
  cargo deny check licenses
fi
