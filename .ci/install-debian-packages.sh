#!/usr/bin/env bash
# Install the Debian packages the tests need (Debian/Ubuntu, as root or with sudo):
#   * the embedded tests: arm-none-eabi-gcc + newlib (libc, libm, rdimon semihosting) and qemu-system-arm
#     (mps2-an500 / mps2-an386);
#   * the browser test of the 3D replay: chromium (headless, software WebGL), driven by Playwright
#     (tests/scenario/test_replay_browser.py).
#
#   bash .ci/install-debian-packages.sh
set -euo pipefail
# already there (the README's test command runs this every time): nothing to install, no root needed
if command -v arm-none-eabi-gcc >/dev/null && command -v qemu-system-arm >/dev/null \
   && [[ "$(arm-none-eabi-gcc -print-file-name=librdimon.a)" == /* ]] && command -v chromium >/dev/null; then
  echo "cross toolchain, QEMU and Chromium already installed: $(arm-none-eabi-gcc --version | head -n 1); $(chromium --version 2>/dev/null)"
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm chromium
arm-none-eabi-gcc --version | head -n 1
qemu-system-arm --version | head -n 1
chromium --version 2>/dev/null
