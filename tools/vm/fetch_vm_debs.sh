#!/usr/bin/env bash
# Downloads (never installs) what the VM integration test boots: Debian's stock kernel, its
# headers + kbuild (to build v4l2loopback out of tree) and v4l2loopback-dkms, and extracts
# them into the cache (capture.md §3f). Idempotent. Needs apt (Debian 12) and network.
#   tools/vm/fetch_vm_debs.sh            cache: ${ODGS_VM_CACHE:-$HOME/.cache/odgs-vm}
set -euo pipefail
cache="${ODGS_VM_CACHE:-$HOME/.cache/odgs-vm}"
mkdir -p "$cache/debs" "$cache/root"
# The ABI name (6.1.0-NN-amd64) the linux-image-amd64 metapackage points at today.
find_image() { apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/{print $2; exit}'; }
image=$(find_image)
if [ -z "$image" ]; then
  apt-get update -qq || true
  image=$(find_image)
fi
if [ -z "$image" ]; then
  echo "fetch_vm_debs: apt-cache knows no linux-image-amd64 (run apt-get update first)" >&2
  exit 1
fi
abi=${image#linux-image-}          # 6.1.0-NN-amd64
common=${abi%-amd64}-common        # 6.1.0-NN-common
kbuild=linux-kbuild-$(echo "$abi" | cut -d. -f1,2)
pkgs=("$image" "linux-headers-$abi" "linux-headers-$common" "$kbuild" v4l2loopback-dkms)
if [ -f "$cache/root/.complete-$abi" ]; then
  echo "fetch_vm_debs: $abi already extracted in $cache/root"
  exit 0
fi
(cd "$cache/debs" && apt-get download "${pkgs[@]}")
for p in "${pkgs[@]}"; do
  deb=$(ls "$cache/debs/${p}"_*.deb | head -1)
  dpkg-deb -x "$deb" "$cache/root"
done
# The headers' Makefile includes the common tree by absolute path: point it into the cache.
mk="$cache/root/usr/src/linux-headers-$abi/Makefile"
sed -i "s|include /usr/src/linux-headers-$common/Makefile|include $cache/root/usr/src/linux-headers-$common/Makefile|" "$mk"
touch "$cache/root/.complete-$abi"
echo "fetch_vm_debs: extracted ${pkgs[*]} into $cache/root"
