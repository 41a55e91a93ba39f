#!/bin/bash
# Which solver settings make the mano step faster on the GPU: the env benchmark at batch 8192,
# K = 16, once per variant below, every variant compiling in its own process side by side and
# timing alone under one lock (see bench_env.sh), then the kernel profile with each top
# kernel's fused HLO (bench/profile_env.py). One JSON line per variant in $OUT/sweep_env.jsonl
# (its "scene" and "matmul_precision" fields say which), the profile in $OUT/profile.txt.
# Usage (device): [LIMIT=seconds] [HAND=mano] experiments/device/sweep_env.sh
source experiments/device/env.sh || exit 1
export XLA_PYTHON_CLIENT_PREALLOCATE=false
LIMIT=${LIMIT:-400} HAND=${HAND:-mano}
lock=/tmp/sweep.lock
variant() {  # variant NAME PRECISION [SceneConfig KEY=VALUE ...]
  local name=$1 precision=$2; shift 2
  JAX_DEFAULT_MATMUL_PRECISION=$precision timeout "$LIMIT" python3 -m graspxl_jax.bench env \
    --json --timing-lock $lock --hand "$HAND" --objects 16 --batch 8192 ${1:+--scene "$@"} \
    >> "$OUT/sweep_env.jsonl" 2> "/tmp/sweep.$name.err" &
}
variant baseline highest
variant contacts32 highest max_contact_points=32
variant contacts48 highest max_contact_points=48
variant elliptic highest cone=elliptic
variant cg highest solver=cg iterations=8
variant precision-high high
variant cg-contacts48 highest solver=cg iterations=8 max_contact_points=48
variant high-contacts48 high max_contact_points=48
( timeout "$LIMIT" python3 bench/profile_env.py --hand "$HAND" --objects 16 --batch 8192 \
    --steps 5 --top 30 --hlo 6 --timing-lock $lock > "$OUT/profile.txt" 2> /tmp/sweep.profile.err ) &
wait
for f in /tmp/sweep.*.err; do echo "== $f"; grep -v warp "$f" | tail -3; done > "$OUT/sweep_env.log"
cat "$OUT/sweep_env.jsonl" "$OUT/sweep_env.log"
