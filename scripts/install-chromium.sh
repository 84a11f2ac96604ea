#!/usr/bin/env bash
# Install a headless-capable Chromium (Debian package `chromium`) if none is on PATH.
# Prints the path of the browser on success; exits non-zero if it cannot be installed.
#   scripts/install-chromium.sh
set -uo pipefail
find_browser() {
  local name
  for name in chromium chromium-browser google-chrome-stable google-chrome; do
    if command -v "$name" >/dev/null 2>&1; then
      command -v "$name"
      return 0
    fi
  done
  return 1
}
if find_browser; then
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "install-chromium: no apt-get here; install Chromium by hand" >&2
  exit 1
fi
sudo=()
if [ "$(id -u)" != 0 ]; then
  if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    sudo=(sudo -n)
  else
    echo "install-chromium: need root (or password-less sudo) to apt-get install chromium" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq >&2 || { echo "install-chromium: apt-get update failed" >&2; exit 1; }
"${sudo[@]}" apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >&2 \
  || { echo "install-chromium: apt-get install chromium failed" >&2; exit 1; }
find_browser || { echo "install-chromium: chromium installed but not on PATH" >&2; exit 1; }
