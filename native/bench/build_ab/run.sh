#!/bin/sh
# Builder A/B: the builder headers (native/include) of git revision $1 against the worktree's, each compiled into
# its own tree_hash binary; the two run alternately, PAIRS times, each taking the best of REPS builds per scene.
# Prints per scene the median best times, new/old (median and range of the pairs), and whether every build of
# both made the same tree byte for byte (the hash of the tree's memory).
# Usage (from the repository root): native/bench/build_ab/run.sh REV [SCENES] [PAIRS] [REPS]
#   SCENES: comma-separated (static_tori,static_soup,static_slivers,mixed230k,crowd,sphere3turn; default all)
#   THREADS=1 or 2 runs one thread count only.
set -e
rev=${1:-HEAD}
scenes=${2:-}
pairs=${3:-3}
reps=${4:-5}
root=$(git rev-parse --show-toplevel)
out=${TMPDIR:-/tmp}/build_ab.$$
mkdir -p "$out/old"
git -C "$root" archive "$rev" native/include | tar -x -C "$out/old"
flags="-O3 -DNDEBUG -Wall -Wno-unused-parameter -ffp-contract=off -march=x86-64-v3 -std=gnu++20"
src=$root/native/bench/build_ab/tree_hash.cpp
inc="-I$root/native/bench -I$root/tests/native"
c++ $flags $inc -I"$out/old/native/include" "$src" -o "$out/old_hash" -ltbb
c++ $flags $inc -I"$root/native/include" "$src" -o "$out/new_hash" -ltbb
echo "build_ab: $rev against the worktree, $pairs pairs, best of $reps builds; load $(cut -d' ' -f1-3 /proc/loadavg)"
i=0
while [ $i -lt "$pairs" ]; do
  "$out/old_hash" "$reps" $scenes | sed 's/^/old /'
  "$out/new_hash" "$reps" $scenes | sed 's/^/new /'
  i=$((i + 1))
done | python3 -c '
import collections, statistics, sys
t = collections.defaultdict(list); h = collections.defaultdict(set)
for line in sys.stdin:
    side, scene, threads, hash_, best = line.split()
    key = (scene, threads.split("=")[1])
    t[key, side].append(float(best.split("=")[1])); h[key].add(hash_)
for key in sorted(h):
    o, n = t[key, "old"], t[key, "new"]
    r = [b / a for a, b in zip(o, n)]
    print("%-14s threads %s  old %.4f s  new %.4f s  new/old %.3f (%.3f-%.3f)  %s" % (key[0], key[1],
          statistics.median(o), statistics.median(n), statistics.median(r), min(r), max(r),
          "same tree" if len(h[key]) == 1 else "TREES DIFFER"))
'
echo "load at end $(cut -d' ' -f1-3 /proc/loadavg)"
rm -rf "$out"
