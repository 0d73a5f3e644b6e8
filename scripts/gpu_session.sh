#!/usr/bin/env bash
# One GPU call's worth of work (device tool), from the repository root there.
# What travels (the device tool carries at most 64 MiB with the tracked tree, so the
# pieces come one call at a time on a warm machine; each is stashed in /tmp there):
#   .whl: wheels the GPU machine lacks: mujoco and mujoco-mjx 3.17.0, evosax, dotmap,
#     trimesh, glfw, PyOpenGL, websockets (pip download for cp312 manylinux;
#     .git/info/exclude ignores it).
#   .gpu_data: what the runs name as data:... (cmu/, more/, robots/ of ../shared), found
#     through GAITEVO_DATA; never committed. Carry it with every call whose runs name
#     data:... (a later call without it found none there).
#   .wp1 .wp2: warp-lang 1.20.1 (a 150 MB wheel): .wp1 holds warp_rest.tar.xz (the
#     package without bin/, examples/, tests/; warp-clang.so is its CPU compiler, not
#     needed on a GPU) and so.00, .wp2 so.01: bin/warp.so xz-compressed (77-81 MB, by
#     the xz that made it) in pieces of split -b 39050000 -d -a 2 (a third, so.02, if
#     any, travels in .whl).
# Usage there: bash scripts/gpu_session.sh [stash|latency|warp|run|agree ...]; results in $OUT.
#   stash:   copy whatever of .wp1 .wp2 .whl came with this call to /tmp/carry.
#   latency: ms per batched physics step, MJX-JAX, at LAT_POPS (default 2,048 and 32,768).
#   warp:    the same rows with MuJoCo Warp (physics.impl=warp), on the same card.
#   run:     RUN_CONFIG (default: default) on the GPU for each seed in SEEDS, each run
#            its own process and time limit (RUN_LIMIT_S), RUN_SET extra overrides; the
#            run folders (no checkpoints) are tarred into $OUT, one as each run ends.
#   rob:     each run of "run" not yet re-simulated: its walker in 50 native worlds a kind
#            (bench_robust) on cores 2-15, beside the call's GPU work ($OUT/NAME.rob.json).
#   bg:      one "run" (the first of SEEDS) in the background: it outlives the call while
#            the machine stays warm (later calls "sleep" to hold it); "bgget" tars it
#            (with BG_CHECKPOINTS=1 its checkpoints too, for re-simulating earlier fronts).
#   agree:   scripts/check_agreement.py on AGREE_RUN (MJX here vs native MuJoCo).
#   cpu:     CPU runs beside the GPU's that outlive the call (setsid) while the machine
#            stays warm: each entry of CPU_RUNS "name|seed|key=value;key=value" is a
#            native `gaitevo run CPU_CONFIG` (default: default) on CPU_CORES_EACH (default 1)
#            cores of 2-15 (2: the native backend's threads, one a core);
#            "cpuget" (a later call) tars them, checkpoints included, into $OUT/cpu.tgz;
#            with CPU_ROBUST=1 each run's walker is then re-simulated on its cores
#            (scripts/bench_robust.py, 50 native worlds a kind) into NAME.rob.json.
#   ab:      CPU work beside the GPU's: for each arm "name=key=value;key=value" in AB_ARMS
#            (space-separated), scripts/bench_walkers.py --config AB_CONFIG (default
#            nominal) on AB_CAPTURES, native, one core a run on cores 2-15 (JAX on the CPU),
#            in the background; "abwait" waits for them. The GPU work stays on cores 0-1.
set -uo pipefail
mkdir -p /tmp/carry
for d in .wp1 .wp2 .whl; do [[ -d $d ]] && cp -rn "$d"/. /tmp/carry/; done
ls /tmp/carry
if [[ ! -d /tmp/site/mujoco ]] && ls /tmp/carry/*.whl >/dev/null 2>&1; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
    --target /tmp/site /tmp/carry/*.whl || exit 1
fi
# warp-lang, once all its pieces have come (a truncated stream does not decode: wait)
if [[ ! -f /tmp/site/warp/bin/warp.so && -f /tmp/carry/warp_rest.tar.xz ]] && ls /tmp/carry/so.* >/dev/null 2>&1; then
  mkdir -p /tmp/site/warp/bin && tar xJf /tmp/carry/warp_rest.tar.xz -C /tmp/site &&
    { cat /tmp/carry/so.* | xz -d -T0 > /tmp/site/warp/bin/warp.so.part 2>/dev/null &&
      mv /tmp/site/warp/bin/warp.so.part /tmp/site/warp/bin/warp.so ||
      { rm -f /tmp/site/warp/bin/warp.so.part; echo "warp-lang: not all pieces yet"; }; }
fi
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 GAITEVO_DATA=$PWD/.gpu_data
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
OUT=${OUT:-/tmp/out}
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee "$OUT/card.txt"
# "key=value;key=value" -> sets=(--set key=value --set key=value)
sets_of() { local kvs kv; sets=(); IFS=';' read -ra kvs <<< "$1"
  for kv in "${kvs[@]}"; do [[ -n $kv ]] && sets+=(--set "$kv"); done; }
# one GPU run of RUN_CONFIG (RUN_LIMIT_S, RUN_SET) into folder $1 with seed $2: its last
# lines and its process wall ("run" calls it in the foreground, "bg" in the background)
gpu_run() {
  local start sets=() kv; for kv in ${RUN_SET:-}; do sets+=(--set "$kv"); done
  rm -rf "$1"; start=$(date +%s.%N)
  timeout "$(( ${RUN_LIMIT_S:-150} + 60 ))" taskset -c 0-1 python3 -m gaitevo run "${RUN_CONFIG:-default}" \
    --out "$1" --quiet --set seed="$2" --set backend=mjx --set export=false \
    --set time_limit_s=${RUN_LIMIT_S:-150} "${sets[@]}" 2>&1 | grep -v warp | tail -3
  echo "seed $2 process wall $(python3 -c "import time; print(round(time.time() - $start, 1))") s"
}
export -f gpu_run
for what in "${@:-latency}"; do
[[ $what == stash ]] && continue
if [[ $what == cpu ]]; then
  # CPU_CORES_EACH cores each from CPU_FIRST_CORE (2: cores 0-1 are the GPU run's), each
  # in its own process session so that it outlives this call (the header says what
  # CPU_RUNS holds); nothing of theirs holds this call's output open (a pipe after
  # "cpu" once waited out the call's limit)
  rm -rf /tmp/cpurepo && mkdir -p /tmp/cpurepo /tmp/cpu && cp -r gaitevo configs mocap_data scripts /tmp/cpurepo/
  [[ -d .gpu_data ]] && cp -r .gpu_data /tmp/cpurepo/
  each=${CPU_CORES_EACH:-1} first=${CPU_FIRST_CORE:-2} i=0
  for e in ${CPU_RUNS:-}; do
    IFS="|" read -r name seed kvs <<< "$e"; sets_of "$kvs"
    cores=$(( first + i * each ))-$(( first + (i + 1) * each - 1 ))
    (cd /tmp/cpurepo && export JAX_PLATFORMS=cpu PYTHONPATH=/tmp/site:/tmp/cpurepo \
      GAITEVO_DATA=/tmp/cpurepo/.gpu_data && setsid bash -c '
      taskset -c "$0" timeout "$1" python3 -m gaitevo run "$2" --out "/tmp/cpu/$3" --quiet \
        --set seed="$4" --set backend=native --set export=false --set checkpoint.every=2 "${@:6}"
      # CPU_ROBUST=1: the run'"'"'s walker re-simulated on the same cores, 50 worlds a kind
      [[ $5 == 1 ]] && taskset -c "$0" python3 scripts/bench_robust.py --runs "/tmp/cpu/$3" \
        --machine "$(grep -m1 "model name" /proc/cpuinfo | cut -d: -f2), ${CPU_CORES_EACH:-1} cores" \
        --json "/tmp/cpu/$3.rob.json" --out /tmp/cpu/rob_$3' "$cores" "${CPU_LIMIT_S:-1500}" \
      "${CPU_CONFIG:-default}" "$name" "$seed" "${CPU_ROBUST:-0}" "${sets[@]}" \
      > /tmp/cpu/$name.log 2>&1 < /dev/null &) > /dev/null 2>&1
    i=$(( i + 1 ))
  done
  sleep 5; ls /tmp/cpu; continue
fi
if [[ $what == cpuget ]]; then
  tail -n 2 /tmp/cpu/*.log | tee "$OUT/cpu_tail.txt"; tar czf "$OUT/cpu.tgz" -C /tmp cpu; continue
fi
if [[ $what == ab ]]; then
  arms=(${AB_ARMS:-base=}); n=${#arms[@]}; cores=14; per=$(( cores / n )); mkdir -p /tmp/ab
  for i in "${!arms[@]}"; do
    name=${arms[$i]%%=*}; sets_of "${arms[$i]#*=}"
    lo=$(( 2 + i * per )); hi=$(( lo + per - 1 ))
    JAX_PLATFORMS=cpu taskset -c $lo-$hi timeout ${AB_LIMIT_S:-560} python3 \
      scripts/bench_walkers.py --config ${AB_CONFIG:-nominal} --backend native \
      --captures ${AB_CAPTURES:-builtin} --seeds ${AB_SEEDS:-0} --jobs $per \
      --budget ${AB_BUDGET:-240} "${sets[@]}" --json "/tmp/ab/ab_$name.json" \
      > "/tmp/ab/ab_$name.log" 2>&1 &
  done
  continue
fi
if [[ $what == abwait ]]; then
  wait; tar czf "$OUT/ab_${AB_TAG:-1}.tgz" -C /tmp/ab . ; rm -rf /tmp/ab; continue
fi
if [[ $what == rob ]]; then
  # each GPU run of this machine not yet re-simulated: its walker in 50 native worlds a
  # kind on cores 2-15 (bench_robust), beside this call's GPU work; the call waits for it
  for d in /tmp/runs/*/; do
    n=$(basename "$d"); [[ -f /tmp/runs/$n.rob.json ]] && continue
    (JAX_PLATFORMS=cpu taskset -c 2-15 python3 scripts/bench_robust.py --runs "$d" \
      --machine "$(cat "$OUT/card.txt")" --json "/tmp/runs/$n.rob.json" --out "/tmp/rob/$n" \
      > "/tmp/runs/$n.rob.log" 2>&1; cp "/tmp/runs/$n.rob.json" "$OUT/" ) &
  done
  continue
fi
if [[ $what == latency ]]; then
  b() { timeout 200 taskset -c 0-1 python3 scripts/bench_rollout.py --backend mjx --seconds 1 --no-bare "$@" \
        2>&1 | grep -v warp | tee -a "$OUT/latency.log"; }
  b --pops ${LAT_POPS:-2048 32768} --json "$OUT/lat_jax.json"
fi
if [[ $what == warp ]]; then
  [[ -f /tmp/site/warp/bin/warp.so ]] || { echo "warp-lang: its pieces did not all come"; exit 1; }
  w() { timeout 300 taskset -c 0-1 python3 scripts/bench_rollout.py --backend mjx --impl warp --seconds 1 \
        --no-bare "$@" 2>&1 | grep -v -e "^Module" -e "iterations limit" -e "print warning" \
        | tee -a "$OUT/latency.log"; }
  w --pops ${LAT_POPS:-2048 32768} --json "$OUT/lat_warp.json"
fi
if [[ $what == run ]]; then
  for seed in ${SEEDS:-0}; do
    gpu_run "/tmp/runs/${RUN_NAME:-gpu}_s$seed" "$seed" | tee -a "$OUT/run.log"
    # each run folder into $OUT as it ends: a call cut short keeps the runs before
    tar czf "$OUT/${RUN_NAME:-gpu}_s${seed}.tgz" -C /tmp/runs --exclude checkpoints \
      --exclude 'checkpoints.*' "${RUN_NAME:-gpu}_s$seed" || true
  done
fi
if [[ $what == bg ]]; then
  # "run" for the first of SEEDS in its own process session, so that it outlives this
  # call while the machine stays warm (later calls chain on with "sleep"), and in a
  # subshell of its own, so that the call's closing "wait" does not wait for it;
  # "bgget" tars its folder into $OUT (checkpoints only with BG_CHECKPOINTS=1)
  seed=${SEEDS%% *}; d=/tmp/runs/${RUN_NAME:-gpu}_s$seed; mkdir -p /tmp/runs
  (setsid bash -c 'gpu_run "$@"' _ "$d" "$seed" > "$d.log" 2>&1 < /dev/null &) > /dev/null 2>&1
  sleep 5; cat "$d.log"; continue
fi
if [[ $what == bgget ]]; then
  for l in /tmp/runs/*.log; do echo "$l"; tail -n 3 "$l"; done | tee -a "$OUT/run.log"
  ex=(--exclude checkpoints --exclude 'checkpoints.*'); [[ ${BG_CHECKPOINTS:-0} == 1 ]] && ex=()
  tar czf "$OUT/bg.tgz" -C /tmp/runs "${ex[@]}" . ; continue
fi
if [[ $what == agree ]]; then
  timeout "${AGREE_LIMIT_S:-200}" python3 scripts/check_agreement.py "${AGREE_RUN}" \
    --json "$OUT/agreement_gpu.json" 2>&1 | grep -v warp | tee "$OUT/agreement.log"
fi
done
wait  # the "rob" re-simulations of this call
