#!/usr/bin/env bash
# Runs the LIGGGHTS benchmark box and `jamgrip bench` on this machine in one run and prints both
# throughputs, their ratios and the end states side by side.
#
#   bench/compare_liggghts.sh              # the 5200-sphere box of shared/bench (1 and 2 threads)
#   bench/compare_liggghts.sh --scaling    # also 5200, 20000 and 80000 spheres (make-box)
#
# Timings on a shared VM swing by +-15 % from run to run, so each configuration runs REPEAT times
# (default 3 for the bench box, 1 for the scaling sizes), alternating the four configurations,
# and the median throughput is reported with the range.
#
# Installs LIGGGHTS from Debian if it is missing. Writes results/liggghts-compare/data.csv and
# bench_box_run.txt (the report), and with --scaling results/throughput/data.csv.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

if ! command -v liggghts >/dev/null 2>&1; then
  echo "installing LIGGGHTS from Debian" >&2
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq liggghts >/dev/null
fi
cargo build --release --quiet --bin jamgrip
jamgrip=$root/target/release/jamgrip

# The committed copies must be the shared benchmark, byte for byte.
if [ -d ../shared/bench ]; then
  cmp -s bench/liggghts_box.in ../shared/bench/liggghts_box.in || { echo "bench/liggghts_box.in differs from shared/bench" >&2; exit 1; }
  cmp -s bench/box_positions.data ../shared/bench/box_positions.data || { echo "bench/box_positions.data differs from shared/bench" >&2; exit 1; }
  cmp -s params/box_positions.csv ../shared/bench/box_positions.csv || { echo "params/box_positions.csv differs from shared/bench" >&2; exit 1; }
fi

# run_liggghts DIR INPUT NPROCS -> "particle_steps_per_second zmean cn ke"
run_liggghts() {
  local dir=$1 input=$2 np=$3 log
  log=$(mktemp)
  if [ "$np" = 1 ]; then
    (cd "$dir" && liggghts -in "$input" -log none) >"$log" 2>&1
  else
    (cd "$dir" && mpirun --allow-run-as-root --oversubscribe -np "$np" liggghts -in "$input" -log none) >"$log" 2>&1
  fi
  awk '
    /^Loop time of/ { t = $4; steps = $9; atoms = $12 }
    /^ +[0-9]+ +[-0-9.e]+ +[-0-9.e]+ +[-0-9.e]+ *$/ { z = $2; cn = $3; ke = $4 }
    END { printf "%.0f %s %s %s\n", atoms * steps / t, z, cn, ke }' "$log"
  rm -f "$log"
}

# run_jamgrip SCENE THREADS -> "particle_steps_per_second zmean cn ke bytes_per_particle"
run_jamgrip() {
  "$jamgrip" bench --scene "$1" --threads "$2" | awk -F': ' '
    $1 == "particle_steps_per_second" { p = $2 } $1 == "mean_height_m" { z = $2 }
    $1 == "mean_coordination" { c = $2 } $1 == "kinetic_energy_j" { k = $2 }
    $1 == "bytes_per_particle" { b = $2 }
    END { printf "%s %s %s %s %s\n", p, z, c, k, b }'
}

median() { tr ' ' '\n' | grep . | sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
range() { tr ' ' '\n' | grep . | sort -g | awk 'NR == 1 { lo = $1 } { hi = $1 } END { printf "%.2f-%.2fM", lo / 1e6, hi / 1e6 }'; }

# The cache-line round trip between the two CPUs, ns: on a VM it moves with where the host put
# the vCPUs, and the 2-thread throughputs move with it (README, "Against LIGGGHTS").
round_trip() { "$jamgrip" core-latency | awk -F': ' '$1 == "core_round_trip_ns" { print $2 }'; }

compare() { # compare LABEL SCENE LIGGGHTS_DIR LIGGGHTS_INPUT REPEAT -> prints, appends to $csv
  local label=$1 scene=$2 ldir=$3 linput=$4 repeat=$5
  local all_l1="" all_l2="" all_j1="" all_j2="" l1 l2 j1 j2 lz lc lk jz jc jk jb jz2 jc2 jk2
  local rt_before rt_after
  rt_before=$(round_trip)
  for _ in $(seq "$repeat"); do
    read -r l1 lz lc lk < <(run_liggghts "$ldir" "$linput" 1)
    read -r j1 jz jc jk jb < <(run_jamgrip "$scene" 1)
    read -r l2 _ _ _ < <(run_liggghts "$ldir" "$linput" 2)
    read -r j2 jz2 jc2 jk2 _ < <(run_jamgrip "$scene" 2)
    all_l1="$all_l1 $l1"; all_l2="$all_l2 $l2"; all_j1="$all_j1 $j1"; all_j2="$all_j2 $j2"
  done
  rt_after=$(round_trip)
  l1=$(echo "$all_l1" | median); l2=$(echo "$all_l2" | median)
  j1=$(echo "$all_j1" | median); j2=$(echo "$all_j2" | median)
  awk -v label="$label" -v l1="$l1" -v l2="$l2" -v j1="$j1" -v j2="$j2" -v lz="$lz" -v lc="$lc" \
      -v lk="$lk" -v jz="$jz" -v jc="$jc" -v jk="$jk" -v jb="$jb" -v jz2="$jz2" -v jc2="$jc2" \
      -v repeat="$repeat" -v r1="$(echo "$all_l1" | range)" -v r2="$(echo "$all_l2" | range)" \
      -v r3="$(echo "$all_j1" | range)" -v r4="$(echo "$all_j2" | range)" \
      -v rt1="$rt_before" -v rt2="$rt_after" 'BEGIN {
    best = (l2 > l1) ? l2 : l1
    printf "== %s (median of %d alternating runs; range in brackets)\n", label, repeat
    printf "liggghts_1proc_particle_steps_per_second: %.0f [%s]\n", l1, r1
    printf "liggghts_2proc_particle_steps_per_second: %.0f [%s]\n", l2, r2
    printf "jamgrip_1thread_particle_steps_per_second: %.0f [%s]\n", j1, r3
    printf "jamgrip_2thread_particle_steps_per_second: %.0f [%s]\n", j2, r4
    printf "ratio_1thread_vs_liggghts_1proc: %.2f\n", j1 / l1
    printf "ratio_2thread_vs_liggghts_1proc: %.2f\n", j2 / l1
    printf "ratio_2thread_vs_liggghts_best: %.2f\n", j2 / best
    printf "ratio_2thread_vs_liggghts_2proc: %.2f\n", j2 / l2
    printf "mean_height_m: liggghts %s jamgrip %s (rel diff %.3f %%; 2 threads %s)\n", lz, jz, 100 * (jz - lz) / lz, jz2
    printf "mean_coordination: liggghts %s jamgrip %s (rel diff %.2f %%; 2 threads %s)\n", lc, jc, 100 * (jc - lc) / lc, jc2
    printf "kinetic_energy_j: liggghts %s jamgrip %s\n", lk, jk
    printf "jamgrip_bytes_per_particle: %s\n", jb
    printf "core_round_trip_ns: before %s after %s\n", rt1, rt2
  }'
  echo "$label,$repeat,$l1,$l2,$j1,$j2,$lz,$jz,$lc,$jc,$lk,$jk,$jb,$rt_before,$rt_after" >>"$csv"
}

header="case,repeats,liggghts_1proc_pss,liggghts_2proc_pss,jamgrip_1thread_pss,jamgrip_2thread_pss,liggghts_mean_height_m,jamgrip_mean_height_m,liggghts_mean_coordination,jamgrip_mean_coordination,liggghts_kinetic_energy_j,jamgrip_kinetic_energy_j,jamgrip_bytes_per_particle,core_round_trip_ns_before,core_round_trip_ns_after"

mkdir -p results/liggghts-compare
csv=results/liggghts-compare/data.csv
echo "$header" >"$csv"
compare "bench_box (5200 spheres, shared/bench/liggghts_box.in)" params/bench_box.yaml bench liggghts_box.in "${REPEAT:-3}" |
  tee results/liggghts-compare/bench_box_run.txt

if [ "${1:-}" = "--scaling" ]; then
  mkdir -p results/throughput
  csv=results/throughput/data.csv
  echo "$header" >"$csv"
  for n in 5200 20000 80000; do
    dir=$(mktemp -d)
    "$jamgrip" make-box --particles "$n" --out "$dir" >/dev/null
    compare "$n" "$dir/box.yaml" "$dir" liggghts_box.in "${SCALING_REPEAT:-1}"
    rm -rf "$dir"
  done
fi
