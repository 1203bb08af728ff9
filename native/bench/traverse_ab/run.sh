#!/bin/sh
# Build and run traverse_ab: old = native/include (traversal, node, leaf and triangle tests) at git revision $1
# (default HEAD), new = the worktree's. The old side is compiled in its own translation unit with
# -Dstbvh=stbvh_old (side_trace.cpp), so headers outside traverse/ can be compared too; the new side is the same
# file compiled against the worktree's headers.
# Usage (from the repository root, after the build dir has libstbvh_core_avx2.a):
#   native/bench/traverse_ab/run.sh REV [--rays N] [--runs R] SCENE...
# $AB_FLAGS is added to the new side's compile flags (e.g. -DSOMETHING for a variant).
set -e
rev=${1:-HEAD}; shift || true
root=$(git rev-parse --show-toplevel)
out=${TMPDIR:-/tmp}/traverse_ab.$$
mkdir -p "$out/old"
git -C "$root" archive "$rev" native/include | tar -x -C "$out/old"
lib=$root/build/native
flags="-O3 -DNDEBUG -fPIE -Wall -Wno-unused-parameter -ffp-contract=off -march=x86-64-v3 -std=gnu++20"
side=$root/native/bench/traverse_ab/side_trace.cpp
c++ $flags -Dstbvh=stbvh_old -DTRAVERSE_AB_FN=traverse_ab_old_intersect -I"$out/old/native/include" -c "$side" -o "$out/old_trace.o"
c++ $flags $AB_FLAGS -DTRAVERSE_AB_FN=traverse_ab_new_intersect -I"$root/native/include" -c "$side" -o "$out/new_trace.o"
c++ $flags -I"$root/native/bench" -I"$root/tests/native" -I"$root/native/include" \
  "$root/native/bench/traverse_ab/traverse_ab.cpp" "$out/old_trace.o" "$out/new_trace.o" -o "$out/traverse_ab" "$lib/libstbvh_core_avx2.a" \
  $(ls /usr/lib/x86_64-linux-gnu/libembree3.so.3* | head -1) -ltbb -lOpenImageIO -lOpenImageIO_Util
"$out/traverse_ab" "$@"
