# Sourced by train.sh and experiment.sh on the device machine. `collect_begin` unpacks a carried
# compile cache (.jaxcache/jaxcache.tar.NN, once per machine) and marks the call's start;
# `collect_start RUN_DIR...` keeps
# $OUT/train.tar (the run directories) up to date with each new checkpoint while runs train, so
# a call cut short still brings back the chunks it finished; `collect_end` writes the last tar
# and the compile cache this call made or was carried (15 MB parts, when it fits in four).
collect_begin() {
  if [ ! -f /tmp/.jaxcache_carried ] && ls .jaxcache/jaxcache.tar.* > /dev/null 2>&1; then
    cat .jaxcache/jaxcache.tar.* | tar xvf - -C /tmp | grep -v '/$' > /tmp/jaxcache.carried
    touch /tmp/.jaxcache_carried
  fi
  touch /tmp/train.start
}
collect_start() {
  collect_runs=("$@")
  ( last=; while sleep 10; do
      now=$(cat "${collect_runs[@]/%//manifest.json}" 2> /dev/null | md5sum)
      if [ "$now" != "$last" ]; then collect_snapshot && last=$now; fi
    done ) &
  collect_watcher=$!
}
collect_snapshot() {
  tar cf "$OUT/train.tar.part" "${collect_runs[@]}" 2> /dev/null \
    && mv "$OUT/train.tar.part" "$OUT/train.tar"
}
collect_end() {
  kill $collect_watcher 2> /dev/null; wait $collect_watcher 2> /dev/null
  tar cf "$OUT/train.tar" "${collect_runs[@]}"
  rm -f "$OUT/train.tar.part"
  # What training compiled (newer than the start) or what was carried in, not the benchmarks'
  # entries of the same call.
  ( cd /tmp && { find jaxcache -type f -newer /tmp/train.start; cat /tmp/jaxcache.carried 2>/dev/null; } \
      | sort -u | tar cf - -T - ) | split -b 15000000 -d - /tmp/jaxcache.tar.
  if [ "$(ls /tmp/jaxcache.tar.* | wc -l)" -le 4 ]; then cp /tmp/jaxcache.tar.* "$OUT/"; fi
  ls -la "$OUT"
  for run in "${collect_runs[@]}"; do
    echo "== $run"; grep -v "^Failed to import" "$run/train.log" | tail -8
  done
}
