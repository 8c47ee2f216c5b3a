# Shared by the tools/bench_*.sh scripts (sourced).
# json FILE KEY -> value (number / null) of a top-level key of an odgs metrics.json.
json() {
  sed -n "s/^  \"$2\": \([^,]*\),\{0,1\}$/\1/p" "$1" | head -1
}
