#!/usr/bin/env bash
# VM integration test of odgs's V4L2 backend against real kernel drivers (capture.md §3f):
# boots Debian's stock kernel in QEMU (software emulation, no KVM needed) with vivid (loop,
# sequence-gap drops, disconnect/reconnect) and v4l2loopback (MJPEG recorded byte for byte
# into a EuRoC folder), then replays that recording on the host with odgs's EuRoC reader.
#   run_vm_test.sh --probe capture_vm_probe --host-tool capture_vm_host --work DIR
# All 12 in-VM checks and the host replay must pass. Exit 0 pass, 1 fail, 77 skipped
# (reason printed) when qemu / busybox-static / the kernel debs are missing:
# `tools/setup.sh --with-vm-tests` installs and fetches them.
# Env: ODGS_VM_CACHE (default ~/.cache/odgs-vm), ODGS_VM_TIMEOUT (s, default 240),
#      ODGS_SKIP_VM_TESTS=1 to skip.
set -uo pipefail
probe="" host_tool="" work=""
while [ $# -gt 0 ]; do
  case "$1" in
    --probe) probe="$2"; shift 2 ;;
    --host-tool) host_tool="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    *) echo "run_vm_test: unknown argument $1" >&2; exit 2 ;;
  esac
done
skip() { echo "SKIPPED: $*"; exit 77; }
[ -n "$probe" ] && [ -n "$host_tool" ] && [ -n "$work" ] || { echo "usage: $0 --probe P --host-tool H --work DIR" >&2; exit 2; }
probe=$(realpath -m "$probe"); host_tool=$(realpath -m "$host_tool"); work=$(realpath -m "$work")
[ "${ODGS_SKIP_VM_TESTS:-0}" = 1 ] && skip "ODGS_SKIP_VM_TESTS=1"
cache="${ODGS_VM_CACHE:-$HOME/.cache/odgs-vm}"
timeout_s="${ODGS_VM_TIMEOUT:-240}"
qemu=$(command -v qemu-system-x86_64) || skip "qemu-system-x86_64 not installed (tools/setup.sh --with-vm-tests)"
busybox=/bin/busybox
[ -x "$busybox" ] && ! ldd "$busybox" >/dev/null 2>&1 || skip "static busybox missing (apt-get install busybox-static)"
vmlinuz=$(ls "$cache"/root/boot/vmlinuz-* 2>/dev/null | sort -V | tail -1)
[ -n "$vmlinuz" ] || skip "no Debian kernel in $cache (run tools/vm/fetch_vm_debs.sh or tools/setup.sh --with-vm-tests)"
abi=${vmlinuz##*/vmlinuz-}
moddir="$cache/root/lib/modules/$abi"
headers="$cache/root/usr/src/linux-headers-$abi"
loopsrc=$(ls -d "$cache"/root/usr/src/v4l2loopback-* 2>/dev/null | head -1)
[ -d "$moddir/kernel" ] || skip "kernel modules of $abi missing in $cache"
[ -f "$headers/Makefile" ] && [ -n "$loopsrc" ] || skip "linux-headers-$abi / v4l2loopback-dkms not extracted in $cache"
command -v make >/dev/null && command -v gcc >/dev/null || skip "gcc/make missing (needed to build v4l2loopback.ko)"

set -e
start=$(date +%s)
rm -rf "$work" && mkdir -p "$work"
# 1. v4l2loopback.ko, built out of tree against the extracted headers (cached).
kobuild="$cache/build/v4l2loopback-$abi"
if [ ! -f "$kobuild/v4l2loopback.ko" ]; then
  mkdir -p "$kobuild" && cp "$loopsrc"/* "$kobuild"/
  echo "run_vm_test: building v4l2loopback.ko for $abi"
  make -s -C "$headers" M="$kobuild" modules >"$kobuild/build.log" 2>&1 || { cat "$kobuild/build.log"; echo "FAIL: v4l2loopback build"; exit 1; }
fi
# 2. Initramfs: busybox, the probe, vivid + its dependency chain, v4l2loopback, fixtures.
ir="$work/initramfs"
mkdir -p "$ir"/{bin,dev,proc,sys,tmp,out,lib/modules,fixtures}
cp "$busybox" "$ir/bin/busybox"
cp "$probe" "$ir/bin/vm_probe"
cp "$kobuild/v4l2loopback.ko" "$ir/lib/modules/"
"$host_tool" make-jpegs "$ir/fixtures" 8 960 480
declare -A kofile=()
while IFS= read -r f; do n=$(basename "$f" .ko); kofile[${n//-/_}]="$f"; done < <(find "$moddir/kernel" -name '*.ko')
order=()
declare -A seen=()
add_module() {  # depth-first: dependencies first
  local name=${1//-/_}
  [ -n "${seen[$name]:-}" ] && return 0
  seen[$name]=1
  local f=${kofile[$name]:-}
  [ -n "$f" ] || return 0  # built in
  local deps
  deps=$(grep -a -o 'depends=[a-z0-9_,-]*' "$f" | head -1 | cut -d= -f2 | tr ',' ' ')
  for d in $deps; do add_module "$d"; done
  cp "$f" "$ir/lib/modules/"
  order+=("$(basename "$f")")
}
add_module vivid
add_module videodev   # v4l2loopback's dependency (already there through vivid)
printf '%s\n' "${order[@]}" > "$ir/modules.order"
cat > "$ir/init" <<'INIT'
#!/bin/busybox sh
/bin/busybox --install -s /bin
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev; mount -t tmpfs tmp /out
echo "ODGS-VM: booted $(uname -r)"
for m in $(cat /modules.order); do
  case "$m" in
    vivid.ko) insmod /lib/modules/$m n_devs=1 node_types=0x1 vid_cap_nr=0 ;;
    *) insmod /lib/modules/$m ;;
  esac || echo "ODGS-VM: FAIL insmod $m"
done
insmod /lib/modules/v4l2loopback.ko video_nr=20 card_label=odgs-loopback max_buffers=4 || echo "ODGS-VM: FAIL insmod v4l2loopback"
sleep 1
/bin/vm_probe list
/bin/vm_probe vivid /dev/video0
/bin/vm_probe loopback /dev/video20 /fixtures /out/rec
# The recording leaves the VM as a tar stream on the second serial port.
stty -F /dev/ttyS1 raw -echo 2>/dev/null
tar -c -C /out rec > /dev/ttyS1
sync; sleep 1
echo "ODGS-VM: DONE"
poweroff -f
INIT
chmod +x "$ir/init"
(cd "$ir" && find . | busybox cpio -o -H newc 2>/dev/null | gzip -1 > "$work/initramfs.gz")
prep=$(( $(date +%s) - start ))
echo "run_vm_test: initramfs $(du -h "$work/initramfs.gz" | cut -f1) (modules: ${order[*]} v4l2loopback.ko), prepared in ${prep}s"
# 3. Boot under TCG.
set +e
boot_start=$(date +%s)
timeout "$timeout_s" "$qemu" -accel tcg,thread=multi -m 768 -smp 2 -display none -monitor none -no-reboot -nic none \
  -serial stdio -serial "file:$work/ttyS1.tar" -kernel "$vmlinuz" -initrd "$work/initramfs.gz" \
  -append "console=ttyS0 rdinit=/init panic=-1 quiet loglevel=3" </dev/null >"$work/console.log" 2>&1
qrc=$?
boot_s=$(( $(date +%s) - boot_start ))
set -e
grep -a "ODGS-VM:\|\[v4l2\]\|producer:" "$work/console.log" || true
if [ $qrc -eq 124 ]; then echo "FAIL: VM did not finish within ${timeout_s}s (console: $work/console.log)"; exit 1; fi
grep -q "ODGS-VM: DONE" "$work/console.log" || { echo "FAIL: VM ended early (rc $qrc); see $work/console.log"; tail -30 "$work/console.log"; exit 1; }
# 4. Replay the VM's recording on the host with odgs's EuRoC reader.
mkdir -p "$work/host"
tar -x -f "$work/ttyS1.tar" -C "$work/host" 2>/dev/null || echo "run_vm_test: warning: tar stream from ttyS1 incomplete"
host_ok=0
if [ -d "$work/host/rec" ]; then
  "$host_tool" check-recording "$work/host/rec" "$ir/fixtures" && host_ok=1
else
  echo "ODGS-VM: FAIL host-replay-of-vm-recording: no recording came back over ttyS1"
fi
passes=$(grep -ac "ODGS-VM: PASS" "$work/console.log" || true)
fails=$(grep -ac "ODGS-VM: FAIL" "$work/console.log" || true)
echo "run_vm_test: VM boot+tests ${boot_s}s, total $(( $(date +%s) - start ))s; in-VM checks: $passes passed, $fails failed; host replay: $([ $host_ok = 1 ] && echo passed || echo failed)"
[ "$fails" -eq 0 ] && [ "$passes" -ge 12 ] && [ $host_ok = 1 ] && exit 0
exit 1
