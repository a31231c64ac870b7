#!/usr/bin/env bash
# Installs what the benchmarks compare against: Open3D's CPU wheel and the libusb it links to.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! ldconfig -p | grep -q libusb-1.0; then
  apt-get update -qq && apt-get install -y -qq libusb-1.0-0
fi
python3 -m pip install -q -e ".[bench]"
