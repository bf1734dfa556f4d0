#!/usr/bin/env bash
# Compares two jamgrip binaries on one thread each, run at the same time, one pinned to each
# core, then with the cores swapped. On a host whose speed drifts from minute to minute, both
# see the same host state, so the ratio of a pair is steadier than that of alternating runs.
#
# usage (from the repository root): bench/pinned_pair.sh BINARY_A BINARY_B [ROUNDS] [SCENE]
# prints one line per pair: "<A> cpu<c> <particle-steps/s> | <B> cpu<c> <particle-steps/s>"
set -euo pipefail
a=${1:?binary A}
b=${2:?binary B}
rounds=${3:-2}
scene=${4:-params/bench_box.yaml}
command -v taskset >/dev/null || { echo "taskset (util-linux) is needed" >&2; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
run() { # binary cpu file
  taskset -c "$2" "$1" bench --scene "$scene" --threads 1 2>/dev/null |
    awk -v n="$(basename "$1")" -v c="$2" '/^particle_steps_per_second:/ {print n" cpu"c" "$2}' > "$3"
}
for _ in $(seq "$rounds"); do
  for cores in "0 1" "1 0"; do
    set -- $cores
    run "$a" "$1" "$out/a" &
    run "$b" "$2" "$out/b" &
    wait
    echo "$(cat "$out/a") | $(cat "$out/b")"
  done
done
