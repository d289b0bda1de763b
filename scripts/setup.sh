#!/usr/bin/env bash
# Installs what vkxform needs to run and test on Debian/Ubuntu, if it is missing: the Vulkan
# loader, Mesa's drivers (lavapipe: software Vulkan on the CPU) and the Khronos validation
# layers. Idempotent: prints what it found or did, installs nothing that is already there.
#
# On Debian 12, whose Mesa is 22.3, it also upgrades Mesa's drivers to 25.0 from
# bookworm-backports (the same LLVM 15; lavapipe 25 runs vkxform's kernels 1.1-1.5x faster and
# makes buffer device addresses pay). The upgrade is system-wide, so every program, a plain
# `target/release/vkxform` included, uses it. VKXFORM_SYSTEM_MESA=1 keeps the system's Mesa.
set -euo pipefail

# The Mesa the upgrade installs (pinned, so every machine runs the same driver).
MESA_BACKPORT=25.0.7-2~bpo12+1

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  sudo="sudo"
fi

if ! command -v dpkg-query >/dev/null 2>&1; then
  echo "setup: not a Debian system; make sure a Vulkan loader, a driver and the validation layers are installed"
  exit 0
fi

installed() {
  dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"
}

updated=0
apt_update() {
  if [ "$updated" -eq 0 ]; then
    $sudo apt-get update -qq
    updated=1
  fi
}

packages=(libvulkan1 mesa-vulkan-drivers vulkan-validationlayers)
missing=()
for p in "${packages[@]}"; do
  installed "$p" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: ${packages[*]} already installed"
else
  echo "setup: installing ${missing[*]}"
  apt_update
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  echo "setup: installed ${missing[*]}"
fi

mesa=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
codename=$(. /etc/os-release 2>/dev/null && echo "${VERSION_CODENAME:-}")
mesa_major=${mesa%%.*}
if [ "${VKXFORM_SYSTEM_MESA:-0}" = "1" ]; then
  echo "setup: keeping the system's Mesa $mesa (VKXFORM_SYSTEM_MESA=1)"
elif [ "$codename" != "bookworm" ]; then
  echo "setup: Mesa $mesa on ${codename:-an unknown release}; no newer one is set up here"
elif [ "${mesa_major:-0}" -ge 25 ] 2>/dev/null; then
  echo "setup: Mesa $mesa is current"
else
  echo "setup: upgrading Mesa $mesa to $MESA_BACKPORT from bookworm-backports (VKXFORM_SYSTEM_MESA=1 keeps $mesa)"
  list=/etc/apt/sources.list.d/bookworm-backports.sources
  if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    printf 'Types: deb\nURIs: http://deb.debian.org/debian\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
      | $sudo tee "$list" >/dev/null
    echo "setup: added $list"
  fi
  updated=0
  apt_update
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
    -t bookworm-backports "mesa-vulkan-drivers=$MESA_BACKPORT" >/dev/null
  echo "setup: Mesa is now $(dpkg-query -W -f='${Version}' mesa-vulkan-drivers)"
fi
