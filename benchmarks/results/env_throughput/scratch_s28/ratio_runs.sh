#!/bin/bash
# Pre-registered (see the empty commit before the results): 5 rounds; each round runs
# `python -m benchmarks.env_throughput --terrain T` for before (75e1948, a worktree at /tmp/wt-before) and after
# (the working tree's HEAD), grass then rock, alternating before/after. One JSON line per run in $1.
# Needs the worktree: git worktree add /tmp/wt-before 75e1948. Run from the repository root.
out=$1
for round in 1 2 3 4 5; do
  for terrain in grass rock; do
    for side in before after; do
      if [ $side = before ]; then dir=/tmp/wt-before; else dir=/work/main; fi
      line=$(cd $dir && /work/main/.venv/bin/python -m benchmarks.env_throughput --terrain $terrain)
      commit=$(git -C $dir rev-parse --short HEAD)
      echo "{\"round\": $round, \"side\": \"$side\", \"commit\": \"$commit\", \"utc\": \"$(date -u +%H:%M:%S)\", \"result\": $line}" >> $out
    done
  done
done
