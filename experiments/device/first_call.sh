#!/bin/bash
# One 10-minute device call: the benchmark sweep (env and generator, <= BENCH_LIMIT s), then
# training chunks of the HANDS side by side in the time left (see train.sh).
# Usage (device): [BENCH_LIMIT=s] [BUDGET=s] experiments/device/first_call.sh "HANDS" [train options]
S=$SECONDS
LIMIT=${BENCH_LIMIT:-300} bash experiments/device/bench_env.sh > /dev/null 2>&1
M=$(( (${BUDGET:-570} - (SECONDS - S)) / 60 - 1 ))
echo "bench took $((SECONDS - S)) s; training minutes: $M" >> "$OUT/bench.log"
hands=$1; shift
if [ "$M" -ge 2 ]; then bash experiments/device/train.sh "$hands" "$M" "$@"; fi
cat "$OUT/bench_env.jsonl" "$OUT/bench_generate.jsonl" "$OUT/bench.log"
