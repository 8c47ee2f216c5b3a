# Shared by the CLI test scripts (tests/runtime/*.sh), sourced after `odgs=$1`: a scratch
# folder removed on exit, a background process killed on exit, failures collected by bad().
tmp=$(mktemp -d)
bg_pid=""  # a background odgs the script started (set to "" once it has been waited for)
trap '[ -n "$bg_pid" ] && kill -9 "$bg_pid" 2> /dev/null; rm -rf "$tmp"' EXIT
fail=0
bad() { echo "FAIL: $*" >&2; fail=1; }
# tiny_log DIR: the generated 64x32, 8-frame log the scripts map (GT poses, depth).
tiny_log() { "$odgs" synth --out "$1" --width 64 --frames 8 --persp-every 0 --quiet || { echo "synth failed" >&2; exit 1; }; }
