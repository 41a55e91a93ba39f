#!/bin/bash
# GPU benchmark sweep: every configuration (env throughput and the generator's sequences/s)
# compiles in its own process, side by side, and times while holding one lock, so the timings
# never overlap. One JSON line per env run in $OUT/bench_env.jsonl, one JSON object per
# generator run in $OUT/bench_generate.jsonl; stderr tails in $OUT/bench_env.log.
# Usage (device): [LIMIT=seconds] [QUICK=1] experiments/device/bench_env.sh
# QUICK=1: only the issues' figures (mano 1024/4096/8192, shadow 4096/8192, mano generator 8192).
source experiments/device/env.sh || exit 1
export XLA_PYTHON_CLIENT_PREALLOCATE=false  # several processes share the card
LIMIT=${LIMIT:-560}
lock=/tmp/bench.lock
env_run() {
  local name=$1; shift
  timeout "$LIMIT" python3 -m graspxl_jax.bench env --json --timing-lock $lock "$@" \
    >> "$OUT/bench_env.jsonl" 2> "/tmp/bench.env-$name.err" &
}
gen_run() {
  local name=$1; shift
  ( timeout "$LIMIT" python3 -m graspxl_jax.bench generate --timing-lock $lock "$@" \
      > "/tmp/bench.gen-$name.json" 2> "/tmp/bench.gen-$name.err"
    python3 -c 'import json,sys; print(json.dumps(json.load(open(sys.argv[1]))))' \
      "/tmp/bench.gen-$name.json" >> "$OUT/bench_generate.jsonl" 2>/dev/null ) &
}
env_run mano-8192 --hand mano --objects 16 --batch 8192
env_run mano-4096 --hand mano --objects 16 --batch 4096
env_run mano-1024 --hand mano --objects 16 --batch 1024
env_run shadow-8192 --hand shadow --objects 16 --batch 8192
env_run shadow-4096 --hand shadow --objects 16 --batch 4096
gen_run mano-8192 --hand mano --batch 8192 --pieces 8 --repeats 1
if [ -z "$QUICK" ]; then
  env_run shadow-1024 --hand shadow --objects 16 --batch 1024
  env_run mano-8192-k1 --hand mano --objects 1 --batch 8192
  gen_run mano-16384 --hand mano --batch 16384 --pieces 8 --repeats 1
  gen_run shadow-8192 --hand shadow --batch 8192 --pieces 8 --repeats 1
fi
wait
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader >> "$OUT/bench_env.log"
for f in /tmp/bench.*.err; do echo "== $f"; tail -4 "$f"; done >> "$OUT/bench_env.log"
cat "$OUT/bench_env.jsonl" "$OUT/bench_generate.jsonl"
