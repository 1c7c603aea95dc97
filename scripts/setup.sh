#!/usr/bin/env bash
# Installs every Debian package that ctx3d's build and tests need. Safe to re-run:
# it only calls apt-get when something is missing.
set -euo pipefail

PACKAGES=(
  g++ make cmake pkg-config
  libpcl-dev libeigen3-dev
  libboost-dev libboost-filesystem-dev libboost-system-dev libboost-graph-dev
  libtinyxml2-dev nlohmann-json3-dev catch2
  libsvm-dev libsvm-tools
  libbenchmark-dev
  libembree-dev libcairo2-dev
  chromium xvfb pcl-tools xdotool
  python3
  libxgboost-dev
  slurm-wlm munge
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "ctx3d setup: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
