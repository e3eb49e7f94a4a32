#!/usr/bin/env bash
# Fuzzes every target for SECONDS (default 60) each, two at a time, from seed corpora made of
# the repository's own files and ../shared's real data (when present); prints, per target, the
# executions run and whether libFuzzer found a crash (its input lands in artifacts/<target>/;
# copy it into regressions/<target>/ once fixed, so `cargo test` replays it).
#
#     tests/fuzz/run.sh 120
set -euo pipefail
cd "$(dirname "$0")"
seconds="${1:-60}"
repo=../..
shared=../../../shared/data
seed() { # target, files…
    local target="$1"; shift
    mkdir -p "corpus/$target"
    for file in "$@"; do [ -f "$file" ] && cp "$file" "corpus/$target/" || true; done
    cp regressions/"$target"/* "corpus/$target/" 2>/dev/null || true
    cp seeds/"$target"/* "corpus/$target/" 2>/dev/null || true
}
seed fap "$repo"/configs/examples/hello.fap "$shared"/xface/faps/*.fap
seed fdp "$shared"/xface/alice.fdp
seed anim
seed smil "$shared"/xface/smil/*.smil
seed phonemes
seed face_config "$repo"/configs/*.ron "$repo"/configs/examples/*.ron "$repo"/tests/data/*.face.ron
seed placement "$repo"/tests/data/*.placement.ron
seed pipeline "$repo"/configs/client/*.ron
seed obj "$repo"/configs/examples/grid.obj
seed wav "$shared"/xface/sample.wav
seed arkit
seed protocol
seed sweep "$repo"/configs/examples/*.sweep.ron
seed plan
export RUSTC_BOOTSTRAP=1
cargo fuzz build --fuzz-dir . -O
targets=(fap fdp anim smil phonemes face_config placement pipeline obj wav arkit protocol sweep plan)
run() {
    local target="$1"
    mkdir -p "artifacts/$target" logs
    cargo fuzz run --fuzz-dir . -O "$target" "corpus/$target" -- \
        -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="artifacts/$target/" > "logs/$target.log" 2>&1 && status=ok || status=CRASH
    local runs
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "logs/$target.log" | grep -o '[0-9]*$' || echo "?")
    printf '%-12s %10s executions  %s\n' "$target" "$runs" "$status"
}
for ((i = 0; i < ${#targets[@]}; i += 2)); do
    run "${targets[i]}" &
    [ -n "${targets[i+1]:-}" ] && run "${targets[i+1]}" &
    wait
done
