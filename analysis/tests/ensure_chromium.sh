#!/usr/bin/env bash
# Make sure a headless Chromium is available for analysis/tests/test_plot.py (the report is
# rendered by a real browser). Installs Debian's `chromium` package when it is missing; needs
# root (as CI and scripts/test-all run). Prints the path of the browser on success.
# HYDROSWEEP_CHROMIUM=/path/to/chrome skips the lookup.
set -euo pipefail
if [ -n "${HYDROSWEEP_CHROMIUM:-}" ] && [ -x "$HYDROSWEEP_CHROMIUM" ]; then echo "$HYDROSWEEP_CHROMIUM"; exit 0; fi
for b in chromium chromium-browser google-chrome; do
  if command -v "$b" >/dev/null 2>&1; then command -v "$b"; exit 0; fi
done
if [ "$(id -u)" != 0 ]; then
  echo "ensure_chromium.sh: chromium is missing and we are not root; install it: apt-get install -y chromium" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get install -y --no-install-recommends chromium >&2 || { apt-get update >&2 && apt-get install -y --no-install-recommends chromium >&2; }
command -v chromium
