#!/usr/bin/env bash
# The arm64 libraries the aarch64 cross build links (cmake/aarch64-linux-gnu.cmake), unpacked from
# Debian's arm64 packages into a folder of their own. Not for: installing them with dpkg, which
# would replace amd64 packages that are not co-installable (libopenexr-dev is not Multi-Arch: same)
# and pull the host's libc to the arm64 version. Running it again changes nothing.
# Usage: bash scripts/arm64-sysroot.sh [DIR]   (default /opt/phongref-arm64)
set -euo pipefail
root=${1:-/opt/phongref-arm64}
# The runtime and -dev packages of what phongref_core and the tests link; libc, libstdc++ and
# libgcc come with g++-aarch64-linux-gnu (/usr/aarch64-linux-gnu), header-only libraries
# (nlohmann-json, CLI11, tinygltf, valijson) from the host's /usr/include.
packages=(libopenexr-dev libopenexr-3-1-30 libimath-dev libimath-3-1-29 zlib1g zlib1g-dev
          libpng16-16 libpng-dev libtinyobjloader2rc10 libtinyobjloader-dev
          libtomlplusplus3 libtomlplusplus-dev libgtest-dev)
stamp="$root/.packages"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "${packages[*]}" ]; then exit 0; fi
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
# apt needs the arm64 package lists to download from; adding the architecture installs nothing.
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  $sudo dpkg --add-architecture arm64
  $sudo apt-get update -q
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && apt-get download -q "${packages[@]/%/:arm64}")
$sudo mkdir -p "$root"
for deb in "$work"/*.deb; do $sudo dpkg-deb -x "$deb" "$root"; done
echo "${packages[*]}" | $sudo tee "$stamp" >/dev/null
echo "arm64-sysroot: unpacked ${#packages[@]} packages into $root"
