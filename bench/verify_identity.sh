#!/usr/bin/env bash
# usage: verify_identity.sh OLD_FGLC NEW_FGLC MESH_DIR...
# Runs `fglc verify --json` with both binaries on every mesh file under the folders and
# compares stdout and the exit status byte for byte. Prints one line per differing file
# and a count at the end; exits 1 when any file differs.
set -u
old=${1:?old binary}; new=${2:?new binary}; shift 2
same=0; differ=0
tmp=$(mktemp -d)
while IFS= read -r -d '' f; do
  "$old" verify --json "$f" >"$tmp/a" 2>"$tmp/ae"; ra=$?
  "$new" verify --json "$f" >"$tmp/b" 2>"$tmp/be"; rb=$?
  if [ $ra -eq $rb ] && cmp -s "$tmp/a" "$tmp/b"; then
    same=$((same + 1))
  else
    differ=$((differ + 1)); echo "DIFFERS $f (exit $ra vs $rb)"
  fi
done < <(find "$@" -type f \( -iname '*.stl' -o -iname '*.obj' -o -iname '*.ply' -o -iname '*.off' -o -iname '*.3mf' \) -print0 | sort -z)
rm -rf "$tmp"
echo "$same identical, $differ differ"
[ $differ -eq 0 ]
