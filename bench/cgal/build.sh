#!/usr/bin/env bash
# Build the CGAL comparison harness with Debian's CGAL (header-only) and g++.
#   apt-get update && apt-get install -y libcgal-dev   (and libtbb-dev for --parallel)
# Output: bench/cgal/build/cgal_si. The Rust benchmark (`cargo bench --bench verify`) runs
# it when present.
set -euo pipefail
cd "$(dirname "$0")"
mkdir -p build
flags=(-O3 -DNDEBUG -std=c++17)
libs=(-lgmp -lmpfr)
if [ -e /usr/include/tbb/tbb.h ] || [ -e /usr/include/oneapi/tbb.h ]; then
  flags+=(-DCGAL_LINKED_WITH_TBB)
  libs+=(-ltbb)
fi
g++ "${flags[@]}" cgal_si.cpp -o build/cgal_si "${libs[@]}"
echo "built bench/cgal/build/cgal_si (${flags[*]})"
