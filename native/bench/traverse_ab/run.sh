#!/bin/sh
# Build and run traverse_ab: old = traverse.h at git revision $1 (default HEAD), new = the worktree's.
# Usage (from the repository root, after the build dir has libstbvh_core_avx2.a):
#   native/bench/traverse_ab/run.sh REV [--rays N] [--runs R] SCENE...
set -e
rev=${1:-HEAD}; shift || true
root=$(git rev-parse --show-toplevel)
out=${TMPDIR:-/tmp}/traverse_ab.$$
mkdir -p "$out"
git -C "$root" show "$rev:native/include/stbvh/traverse/traverse.h" |
  sed 's/^namespace stbvh {/namespace stbvh { namespace old {/; s/^}  \/\/ namespace stbvh/}}  \/\/ namespace stbvh::old/' |
  sed -E 's/\b(tie_margin|intersect_inner|prefetch_node|prefetch_first_line|prefetch_stacked|traverse_closest|traverse_any)\b/\1_old/g' > "$out/old_traverse.h"
lib=$root/build/native
c++ -O3 -DNDEBUG -fPIE -Wall -Wno-unused-parameter -ffp-contract=off -march=x86-64-v3 -std=gnu++20 \
  -DSTBVH_OLD_TRAVERSE="\"$out/old_traverse.h\"" -I"$root/native/bench" -I"$root/tests/native" -I"$root/native/include" \
  "$root/native/bench/traverse_ab/traverse_ab.cpp" -o "$out/traverse_ab" "$lib/libstbvh_core_avx2.a" \
  $(ls /usr/lib/x86_64-linux-gnu/libembree3.so.3* | head -1) -ltbb -lOpenImageIO -lOpenImageIO_Util
"$out/traverse_ab" "$@"
