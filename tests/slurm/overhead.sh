#!/usr/bin/env bash
# Measures what a sweep on Slurm costs on top of its work: planning, writing and submitting the
# job array, the wait until the first array task starts, and the whole array; then the same
# tasks run here with `--local --jobs 1` and `--jobs 2`. Needs a running cluster (start.sh).
#
#     tests/slurm/overhead.sh configs/examples/study.sweep.ron /tmp/overhead [path/to/xface]
set -euo pipefail
sweep="$1"; study="$2"; xface="${3:-target/release/xface}"
now() { date +%s.%N; }
ms() { echo "($2 - $1) * 1000 / 1" | bc; }
rm -rf "$study"
t0=$(now); "$xface" sweep plan "$sweep" -o "$study" > /dev/null
t1=$(now); "$xface" sweep slurm "$study" --submit > /dev/null
t2=$(now)
until [ -e "$study/logs/task-0.out" ]; do sleep 0.005; done
t3=$(now)
until "$xface" sweep status "$study" > /dev/null; do sleep 0.02; done
t4=$(now)
tasks=$("$xface" sweep status "$study" | cut -d' ' -f1)
echo "plan $(ms "$t0" "$t1") ms; sweep slurm --submit $(ms "$t1" "$t2") ms;" \
    "first array task started $(ms "$t2" "$t3") ms later; all $tasks tasks finished $(ms "$t0" "$t4") ms after planning began"
for jobs in 1 2; do
    rm -rf "$study/tasks"
    t0=$(now); "$xface" sweep run "$study" --local --jobs "$jobs" > /dev/null; t1=$(now)
    echo "sweep run --local --jobs $jobs: $(ms "$t0" "$t1") ms"
done
