#!/usr/bin/env bash
# Installs the Debian 12 packages odgs needs (idempotent) and builds Release into build/.
#   tools/setup.sh [--with-vm-tests] [--with-fuzz] [--no-build] [--sanitize | --tsan]
# --sanitize builds build-sanitize/ (ASan + UBSan), --tsan build-tsan/ (ThreadSanitizer).
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libopencv-dev libyaml-cpp-dev nlohmann-json3-dev libcpp-httplib-dev libceres-dev libopengv-dev
  libcamera-dev libv4l-dev libnanoflann-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  gnuplot-nox  # odgs bench: the plots
  python3 chromium  # tests/runtime/viewer_browser.py: the viewer page in a headless browser
)
# Host tools of the VM test. The guest kernel, its headers and v4l2loopback-dkms are only
# downloaded and extracted (tools/vm/fetch_vm_debs.sh), never installed on the host.
VM_PACKAGES=(qemu-system-x86 busybox-static cpio v4l-utils)
# tools/fuzz.sh: clang with libFuzzer and the sanitizer runtimes.
FUZZ_PACKAGES=(clang libclang-rt-14-dev)
with_vm=0

build=1
sanitize=OFF
tsan=OFF
for arg in "$@"; do
  case "$arg" in
    --with-vm-tests) PACKAGES+=("${VM_PACKAGES[@]}"); with_vm=1 ;;
    --with-fuzz) PACKAGES+=("${FUZZ_PACKAGES[@]}") ;;
    --no-build) build=0 ;;
    --sanitize) sanitize=ON ;;
    --tsan) tsan=ON ;;
    -h|--help) sed -n '2,3p' "$0"; exit 0 ;;
    *) echo "setup.sh: unknown option $arg" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup.sh: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
else
  echo "setup.sh: all Debian packages present"
fi

if ((with_vm)); then
  tools/vm/fetch_vm_debs.sh
fi

if ((build)); then
  builddir=build
  [ "$sanitize" = ON ] && builddir=build-sanitize
  [ "$tsan" = ON ] && builddir=build-tsan
  if [ ! -f "$builddir/CMakeCache.txt" ]; then
    cmake -S . -B "$builddir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DODGS_SANITIZE="$sanitize" -DODGS_TSAN="$tsan"
  fi
  cmake --build "$builddir" -j "$(nproc)"
  echo "setup.sh: built $builddir/odgs"
fi
