#!/usr/bin/env bash
# Install agriloc's build and test dependencies on Debian 12 (idempotent).
# Usage: sudo tools/install-deps.sh      (a no-op when everything is present)
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  libeigen3-dev
  cyclonedds-dev cyclonedds-tools
  libusb-1.0-0-dev
  libsystemd-dev systemd
  libyaml-cpp-dev
  libexpected-dev
  liblz4-dev libzstd-dev libsqlite3-dev
  libgtest-dev libgmock-dev
  libfastrtps-dev libfastcdr-dev
  libbenchmark-dev
  clang libclang-rt-14-dev
  can-utils
  dpkg-dev file
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
