#!/usr/bin/env bash
# Does the default thread count hold up on a busy machine? Runs `fglc optimize` of top3d's
# 60×20×4 cantilever (specs/top3d_60x20x4.fgl cut to $ITERS iterations) as a user runs
# it, with $LOOPS busy-loop processes on the machine, for `--threads 1` and the default
# thread count, interleaved over $ROUNDS rounds; prints every run (wall and CPU seconds,
# load average), the medians and the ratio default / single per build (the target: at
# most 1.1). LOOPS=0 makes it the quiet-machine comparison of the builds.
#
# usage: bench/busy.sh [FGLC ...]   (default: target/release/fglc; give a baseline build
#                                    as a second binary to compare in the same rounds)
# env:   ITERS=20 LOOPS=2 ROUNDS=3
#
# Compare builds of the same profile: the `cargo bench` build (codegen-units = 1) of one
# source took 12 % more CPU than its `cargo build --release` build (bench/top3d/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
ITERS=${ITERS:-20}
LOOPS=${LOOPS:-2}
ROUNDS=${ROUNDS:-3}
bins=("$@")
if [ ${#bins[@]} -eq 0 ]; then
  cargo build --release --quiet
  bins=(target/release/fglc)
fi
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
sed "s/max_iterations  = 200/max_iterations  = $ITERS/" specs/top3d_60x20x4.fgl > "$work/spec.fgl"
grep -q "max_iterations  = $ITERS\$" "$work/spec.fgl" || { echo "could not set max_iterations"; exit 2; }
for _ in $(seq 1 "$LOOPS"); do
  bash -c 'while :; do :; done' &
  pids+=($!)
done
sleep 0.2
echo "fglc optimize top3d 60x20x4, $ITERS iterations, $LOOPS busy loop(s), $ROUNDS rounds; load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "| build | threads | round | wall s | s/iteration | CPU s | load avg |"
echo "|---|---|---|---|---|---|---|"
TIMEFORMAT='%R %U %S'
for r in $(seq 1 "$ROUNDS"); do
  for b in "${!bins[@]}"; do
    for t in 1 default; do
      args=()
      [ "$t" = 1 ] && args=(--threads 1)
      { time "${bins[$b]}" optimize "$work/spec.fgl" -o "$work/out$b" --quiet "${args[@]}" >/dev/null; } 2> "$work/time"
      read -r wall user sys < "$work/time"
      echo "$b $t $wall" >> "$work/walls"
      awk -v n="${bins[$b]}" -v t="$t" -v r="$r" -v w="$wall" -v u="$user" -v s="$sys" -v i="$ITERS" \
        -v l="$(cut -d' ' -f1 /proc/loadavg)" \
        'BEGIN { printf "| %s | %s | %d | %.3f | %.4f | %.2f | %s |\n", n, t, r, w, w / i, u + s, l }'
    done
  done
done
echo
for b in "${!bins[@]}"; do
  med() { awk -v b="$b" -v t="$1" '$1 == b && $2 == t { print $3 }' "$work/walls" | sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
  single=$(med 1)
  default=$(med default)
  awk -v n="${bins[$b]}" -v s="$single" -v d="$default" -v i="$ITERS" \
    'BEGIN { printf "%s: median --threads 1 %.3f s (%.4f s/it), default %.3f s (%.4f s/it), default / single = %.2f\n", n, s, s / i, d, d / i, d / s }'
done
