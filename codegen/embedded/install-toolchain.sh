#!/usr/bin/env bash
# Install the cross toolchain and emulator the embedded tests need (Debian/Ubuntu, as root or with sudo):
#   arm-none-eabi-gcc + newlib (libc, libm, rdimon semihosting) and qemu-system-arm (mps2-an500 / mps2-an386).
#
#   bash codegen/embedded/install-toolchain.sh
set -euo pipefail
# already there (the README's test command runs this every time): nothing to install, no root needed
if command -v arm-none-eabi-gcc >/dev/null && command -v qemu-system-arm >/dev/null \
   && [[ "$(arm-none-eabi-gcc -print-file-name=librdimon.a)" == /* ]]; then
  echo "cross toolchain and QEMU already installed: $(arm-none-eabi-gcc --version | head -n 1)"
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
arm-none-eabi-gcc --version | head -n 1
qemu-system-arm --version | head -n 1
