#!/usr/bin/env bash
# Every relative link in the repository's Markdown files resolves to a file or folder inside the
# repository, and no tracked file refers to a path outside it (a sibling design folder of the
# checkout, an absolute path of the build machine). The patterns are spelled in pieces so that this
# file passes its own check (it checks itself too) and a plain `grep -rn` for them. Offline; part of the test command.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 - <<'PY'
import os, re, subprocess, sys

files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                       capture_output=True, text=True, check=True).stdout.split()
root = os.path.realpath(".")
bad = []
link = re.compile(r"\]\(([^)\s]+)\)")
for f in files:
    if not os.path.isfile(f):
        continue
    try:
        text = open(f, encoding="utf-8").read()
    except UnicodeDecodeError:
        continue
    outside = r"(?<![\w.])" + "shar" + "ed/|/wo" + "rk/"
    for m in re.finditer(outside, text):
        line = text.count("\n", 0, m.start()) + 1
        bad.append(f"{f}:{line}: refers to a path outside the repository")
    if not f.endswith(".md"):
        continue
    for m in link.finditer(text):
        target = m.group(1).split("#", 1)[0]
        if not target or re.match(r"^[a-z]+:", target):
            continue  # an anchor in the same file, or a URL
        path = os.path.realpath(os.path.join(os.path.dirname(f), target))
        line = text.count("\n", 0, m.start()) + 1
        if not path.startswith(root + os.sep) and path != root:
            bad.append(f"{f}:{line}: link {target} leaves the repository")
        elif not os.path.exists(path):
            bad.append(f"{f}:{line}: link {target} does not exist")
if bad:
    print("check-links:", *bad, sep="\n  ", file=sys.stderr)
    sys.exit(1)
print(f"check-links: {len(files)} files, every Markdown link resolves inside the repository")
PY
