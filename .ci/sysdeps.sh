#!/usr/bin/env bash
# Install the Debian packages cosimshaft's build and test hosts need, if missing:
# libtbb12 (ecospy's native engine links libtbb.so.12) and gcc-mingw-w64-x86-64 (the
# native FMUs' win64 binaries are cross-compiled with it) and chromium (the headless
# browser tests/test_report_browser.py opens the run report in, through playwright).
set -euo pipefail
missing=()
ldconfig -p 2>/dev/null | grep -q 'libtbb\.so\.12' || missing+=(libtbb12)
command -v x86_64-w64-mingw32-gcc >/dev/null || missing+=(gcc-mingw-w64-x86-64)
[ -x /usr/bin/chromium ] || missing+=(chromium)
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
if [ "$(id -u)" = "0" ]; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
else
  echo "missing Debian packages: run 'sudo apt-get install ${missing[*]}'" >&2
  exit 1
fi
