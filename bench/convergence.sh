#!/bin/sh
# Regenerate the convergence tables of docs/paper-reproduction.md (markdown on stdout).
#
#   bench/convergence.sh            # both examples: both models at voxel/10, 15, 20,
#                                   # the partial-volume model also at voxel/25, 30
#   bench/convergence.sh quick      # both models at voxel/10 only (a minute or two)
#
# Every solve runs in its own child process (peak memory is its own). The finest runs
# need about 3 GB and several minutes each on a loaded 2-core machine; run this alone.
set -e
cd "$(dirname "$0")/.."
case "${1:-full}" in
  quick) nice cargo bench --bench analyze -- convergence 10 ;;
  full)
    nice cargo bench --bench analyze -- convergence threshold 10 15 20 pv 10 15 20 25 30
    ;;
  *) echo "usage: $0 [quick|full]" >&2; exit 2 ;;
esac
