#!/bin/bash
# One 10-minute device call: the env benchmark sweep (<= 5 min), the generation benchmark
# (<= 3 min), then training chunks of mano and shadow side by side in the time left.
S=$SECONDS
LIMIT=${BENCH_LIMIT:-300} bash experiments/device/bench_env.sh > /dev/null 2>&1
source experiments/device/env.sh || exit 1
timeout ${GEN_LIMIT:-170} python3 -m graspxl_jax.generate bench --hand mano --batch 8192 --pieces 8 \
  --repeats 2 > "$OUT/bench_generate.json" 2> /tmp/bench_generate.err
tail -5 /tmp/bench_generate.err >> "$OUT/bench_env.log"
M=$(( (${BUDGET:-570} - (SECONDS - S)) / 60 - 1 ))
echo "training minutes: $M" >> "$OUT/bench_env.log"
if [ "$M" -ge 2 ]; then
  bash experiments/device/train.sh "mano shadow" "$M" --objects .objs/train --steps 48000000 \
    --set curriculum.chunk_steps=2000000 curriculum.fixed_fraction=0.6
fi
cat "$OUT/bench_env.jsonl" "$OUT/bench_generate.json"
tail -c 2500 "$OUT/bench_env.log"
