#!/usr/bin/env bash
# Installs the Debian 12 packages dsr needs to build and test. Idempotent: it does nothing when
# every package is already installed. Run as root (or with sudo).
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config
  libglm-dev libtbb-dev libopenexr-dev libdeflate-dev libopenimageio-dev
  libtinygltf-dev libxxhash-dev nlohmann-json3-dev libstb-dev libcli11-dev libhwy-dev libembree-dev fonts-dejavu-core
  libgtest-dev libbenchmark-dev libssl-dev parallel chromium
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages are installed"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends "${missing[@]}"
