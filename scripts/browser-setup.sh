#!/usr/bin/env bash
# Installs what the real-browser test of `linarm serve` needs: Debian's headless Chromium and its
# WebDriver (chromedriver). Idempotent; quiet when done. Called by scripts/test.sh.
set -euo pipefail
pkgs=(chromium chromium-driver)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "browser-setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
command -v chromedriver >/dev/null || { echo "browser-setup: chromedriver not on PATH after install" >&2; exit 1; }
