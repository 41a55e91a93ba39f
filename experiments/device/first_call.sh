#!/bin/bash
# One 10-minute device call: a benchmark script (<= BENCH_LIMIT s), then training chunks of the
# HANDS side by side in the time left (see train.sh).
# BENCH=bench_env (default: the env and generator sweep) or BENCH=sweep_env (solver variants
# of the env and the generator; PROFILE=1 adds the kernel profile).
# Usage (device): [BENCH=...] [BENCH_LIMIT=s] [BUDGET=s] experiments/device/first_call.sh "HANDS" [train options]
S=$SECONDS
bench=${BENCH:-bench_env}
LIMIT=${BENCH_LIMIT:-300} bash "experiments/device/$bench.sh" > /dev/null 2>&1
M=$(( (${BUDGET:-570} - (SECONDS - S)) / 60 - 1 ))
echo "$bench took $((SECONDS - S)) s; training minutes: $M" >> "$OUT/$bench.log"
hands=$1; shift
if [ "$M" -ge 2 ]; then bash experiments/device/train.sh "$hands" "$M" "$@"; fi
cat "$OUT"/*.jsonl "$OUT/$bench.log" 2>/dev/null
