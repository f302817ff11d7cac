#!/usr/bin/env bash
# Install the Debian libraries cosimshaft's test hosts need, if missing.
# ecospy's native engine links libtbb.so.12 (Debian package libtbb12).
set -euo pipefail
if ldconfig -p 2>/dev/null | grep -q 'libtbb\.so\.12'; then
  exit 0
fi
if [ "$(id -u)" = "0" ]; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libtbb12 >/dev/null
else
  echo "libtbb12 is missing: run 'sudo apt-get install libtbb12' (needed by ecospy)" >&2
  exit 1
fi
