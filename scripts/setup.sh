#!/usr/bin/env bash
# Installs what vkxform needs to run and test on Debian/Ubuntu, if it is missing: the Vulkan
# loader, Mesa's drivers (lavapipe: software Vulkan on the CPU) and the Khronos validation
# layers. Idempotent: prints what it found or did, installs nothing that is already there.
set -euo pipefail

packages=(libvulkan1 mesa-vulkan-drivers vulkan-validationlayers)
missing=()
if command -v dpkg-query >/dev/null 2>&1; then
  for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
else
  echo "setup: not a Debian system; make sure a Vulkan loader, a driver and the validation layers are installed"
  exit 0
fi

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: ${packages[*]} already installed"
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  sudo="sudo"
fi
echo "setup: installing ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: installed ${missing[*]}"
