#!/bin/bash
# GPU env benchmark sweep: every configuration compiles in its own process, side by side,
# and times while holding one lock, so the timings never overlap. One JSON line per run in
# $OUT/bench_env.jsonl, logs in $OUT/bench_env.log.  Usage (device): experiments/device/bench_env.sh
source experiments/device/env.sh || exit 1
export XLA_PYTHON_CLIENT_PREALLOCATE=false  # several processes share the card
LIMIT=${LIMIT:-560}
lock=/tmp/bench_env.lock
run() {
  local name=$1; shift
  timeout "$LIMIT" python3 -m graspxl_jax.bench env --json --timing-lock $lock "$@" \
    >> "$OUT/bench_env.jsonl" 2> "/tmp/bench_env.$name.err" &
}
run shadow-8192 --hand shadow --objects 16 --batch 8192
run shadow-8192-prof --hand shadow --objects 16 --batch 8192 --profile  # its row comes last
run shadow-4096 --hand shadow --objects 16 --batch 4096
run shadow-1024 --hand shadow --objects 16 --batch 1024
run mano-8192 --hand mano --objects 16 --batch 8192
run mano-4096 --hand mano --objects 16 --batch 4096
run mano-1024 --hand mano --objects 16 --batch 1024
run mano-8192-k1 --hand mano --objects 1 --batch 8192
# Does parallel LLVM compilation shorten the compile? (same program as mano-8192)
XLA_FLAGS="$XLA_FLAGS --xla_gpu_enable_llvm_module_compilation_parallelism=true" \
  run mano-8192-par --hand mano --objects 16 --batch 8192
wait
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader >> "$OUT/bench_env.log"
for f in /tmp/bench_env.*.err; do echo "== $f"; tail -5 "$f"; done >> "$OUT/bench_env.log"
cat "$OUT/bench_env.jsonl"
