#!/usr/bin/env bash
# The paper-scale campaign on one GPU (docs/training.md, "The paper-scale campaign"). Every stage
# skips what is done and continues what was killed, so the same command, run again, goes on
# where the last one stopped; `save` and `restore` carry the state from one short GPU window to
# the next (scripts/carry.py). Every number is in the configs named below.
#   features: drag-only deformation pools (configs/data/pools-drag-train.yaml), F_feat pre-trained
#             at N = 10,000, D = 512 (configs/pretrain.yaml + pretrain-drag.yaml + pretrain-paper.yaml),
#             exported from its last epoch                                 -> runs/f_feat.pt
#   data:     the paper's 1,300 oracle transitions (configs/collect/paper-oracle.yaml) -> data/paper/oracle
#   fit:      round 1: FCBV-Net on them (configs/fcbv.yaml + fcbv-paper-oracle.yaml, 100 epochs) -> runs/fcbv-paper-oracle
#   round2:   the round-1 model's ~1,100 self-supervised transitions, half of its actions random
#             (configs/collect/paper-self-supervised.yaml)                -> data/paper/self_supervised
#   round3:   the oracle's re-labels of 64 % of their states (configs/collect/paper-relabel.yaml); FCBV-Net
#             and Sim-SF on all three folders (configs/fcbv-paper-relabelled.yaml, sim-sf-paper-relabelled.yaml)
#   x4:       our second FCBV-Net row: 5,200 oracle transitions, the 1,300 continued (configs/collect/
#             paper-oracle-x4.yaml), and FCBV-Net on them (configs/fcbv-paper-oracle-x4.yaml)
#   eval:     configs/eval/paper-scale.yaml: FCBV-Net, FCBV-Net on 5,200, Sim-SF, UGM-PolicyTransfer,
#             random and the oracle on the same seeded starts, seen and unseen, 20 trials each, at
#             most 8 actions                                               -> runs/eval-paper-scale
#   export:   the FCBV-Net's ONNX graphs (N = 10,000)                      -> runs/export-paper-scale
#   zoo:      `fcbv zoo add` of FCBV-Net and of the 5,200 row with the evaluation's metrics, into
#             $ZOO_MANIFEST (default runs/paper/zoo/manifest.json; checkpoints/manifest.json ships them)
# Data (pools, collections) are made again on each machine, where a stage that is not done needs
# them; models travel as checkpoints. A model's "done" file (runs/NAME/done) and runs/f_feat.pt
# mark finished work; each run resumes from runs/NAME/checkpoints/last.ckpt, written every epoch.
#
# Usage: [VAR=...] bash scripts/paper_scale.sh [MODE]
#   run (default)      the stages of $STAGES, in the order above
#   background         the same, started under setsid nohup (output in runs/paper/log); returns at once
#   poll [SECONDS]     follow a background run for at most SECONDS (default 540): stage lines, the
#                      running steps' last log lines, epochs; exit 0 when it finished well, 99 while
#                      it still runs, else the run's exit code
#   status             what is done, what runs, what `save` would carry
#   stop               end a background run (its whole process group: the fits and collections too)
#   save DIR           the state the remaining stages need, as parts of at most 15 MiB in DIR
#   restore DIR        put a saved state back (also: CARRY=DIR before run or background, where a
#                      folder with nothing saved yet is passed over)
# Variables: DEVICE (cuda:0; cpu), STAGES ("features data fit round2 round3 x4 eval export zoo"),
#   JOBS (1; 2 fits FCBV-Net and Sim-SF side by side), SIM_SF (1; 0 leaves Sim-SF out: it cannot
#   travel between windows), CARRY (a saved folder to restore first), ZOO_MANIFEST, ZOO_NAME
#   (fcbv-paper), FCBV (fcbv), PYTHON (python), OVERLAY (a folder of configs stacked after each
#   config of the same relative path, e.g. tests/paper_scale_tiny), POOL_ARGS, PRETRAIN_ARGS,
#   COLLECT_ARGS, RELABEL_ARGS, FIT_ARGS, EVAL_ARGS (appended to the stage's commands),
#   CARRY_OPTIMIZER_MIB (20: a carried checkpoint above it travels without its optimizer state),
#   CARRY_PART_MIB (15: the largest part `save` writes), CARRY_MAX_MIB (60: a larger file stays behind),
#   POLL_EVERY (30: seconds between poll's progress lines).
set -euo pipefail
SELF=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/$(basename "${BASH_SOURCE[0]}")
ROOT=$(dirname "$(dirname "$SELF")")
if [ "$(pwd -P)" = "$(cd "$ROOT" && pwd -P)" ]; then C=configs; else C=$ROOT/configs; fi
DEVICE=${DEVICE:-cuda:0}; FCBV=${FCBV:-fcbv}; PYTHON=${PYTHON:-python}; JOBS=${JOBS:-1}; SIM_SF=${SIM_SF:-1}
ALL_STAGES="features data fit round2 round3 x4 eval export zoo"
STAGES=${STAGES:-$ALL_STAGES}; OVERLAY=${OVERLAY:-}
ZOO_MANIFEST=${ZOO_MANIFEST:-runs/paper/zoo/manifest.json}; ZOO_NAME=${ZOO_NAME:-fcbv-paper}
# the *_ARGS strings as arrays (of other names: an array is not exported, and a background run
# starts this script again, which reads them from the environment)
read -ra POOL_X <<< "${POOL_ARGS:-}"; read -ra PRETRAIN_X <<< "${PRETRAIN_ARGS:-}"
read -ra COLLECT_X <<< "${COLLECT_ARGS:-}"; read -ra RELABEL_X <<< "${RELABEL_ARGS:-}"
read -ra FIT_X <<< "${FIT_ARGS:-}"; read -ra EVAL_X <<< "${EVAL_ARGS:-}"
if [ "$DEVICE" = cpu ]; then
  TRAIN=(--trainer.accelerator cpu); POOL=(); COLLECT=(); MODEL=(); RELABEL=(); EVAL=()
else  # a GPU simulates many garments in one batch (the configs' batch sizes are a GPU's)
  TRAIN=(--trainer.accelerator gpu --trainer.devices 1 --trainer.enable_progress_bar false)
  POOL=(--pools.device "$DEVICE" --pools.batch_size 128)   # as configs/data/pools-drag-train.yaml says for a GPU
  COLLECT=(--collect.device "$DEVICE"); MODEL=(--collect.model_device "$DEVICE"); RELABEL=(--relabel.device "$DEVICE")
  EVAL=(--evaluate.device "$DEVICE" --evaluate.model_device "$DEVICE")
fi
P=runs/paper  # this campaign's own files: stages.log, logs/, done/, made/, log, pid, rc
ORACLE=runs/fcbv-paper-oracle; X4=runs/fcbv-paper-oracle-x4; FINAL=runs/fcbv-paper-relabelled; SIMSF=runs/sim-sf-paper-relabelled
EVAL_OUT=runs/eval-paper-scale; EXPORT_OUT=runs/export-paper-scale

log() { mkdir -p $P; echo "$(date -u +%Y-%m-%dT%H:%M:%SZ) $*" >> $P/stages.log; echo "paper_scale: $*"; }
has() { [[ " $STAGES " == *" $1 "* ]]; }
cfg() {  # CONFIG...: --config flags, each config followed by its overlay if there is one
  CFG=(); local c
  for c in "$@"; do
    CFG+=(--config "$C/$c")
    if [ -n "$OVERLAY" ] && [ -f "$OVERLAY/$c" ]; then CFG+=(--config "$OVERLAY/$c"); fi
  done
}
step() {  # NAME COMMAND...: one command, its output in runs/paper/logs/NAME.log
  local name=$1; shift
  mkdir -p $P/logs
  "$@" > $P/logs/$name.log 2>&1 || { local rc=$?; tail -20 $P/logs/$name.log; log "$name failed (exit $rc, $P/logs/$name.log)"; return $rc; }
}
need() {  # FILE WHAT: stop with a message when a stage's input is missing
  [ -e "$1" ] || { log "missing $1 ($2)"; exit 1; }
}
made() { [ -f $P/made/$1 ] && [ -f data/paper/$1/manifest.json ]; }  # data made on this machine (never carried)
stage_done() {
  case $1 in
    features) [ -f runs/f_feat.pt ] ;;
    fit) [ -f $ORACLE/done ] ;;
    x4) [ -f $X4/done ] ;;
    round3) { [ -f $FINAL/done ] && { [ "$SIM_SF" = 0 ] || [ -f $SIMSF/done ]; }; } || stage_done eval ;;  # evaluated: Sim-SF's models need not come back
    eval) [ -f $P/done/eval ] && [ "$(cat $P/done/eval)" = "$(eval_configs)" ] ;;
    export) [ -f $P/done/export ] && [ -f $EXPORT_OUT/policy.json ] ;;   # made where it runs, never carried
    zoo) [ -f $P/done/zoo ] && [ -f "$ZOO_MANIFEST" ] ;;
    data) made oracle || { stage_done fit && stage_done round3 && stage_done x4; } ;;
    round2) made self_supervised || stage_done round3 ;;
  esac
}
eval_configs() { if [ "$SIM_SF" = 1 ]; then echo eval/paper-scale.yaml; else echo eval/paper-scale.yaml eval/paper-scale-no-sim-sf.yaml; fi; }

fit() {  # NAME CONFIG... [-- EXTRA...]: one training run unless done; a killed or carried one resumes from last.ckpt
  local name=$1; shift
  local configs=() extra=() resume=() last=runs/$name/checkpoints/last.ckpt
  while [ $# -gt 0 ] && [ "$1" != -- ]; do configs+=("$1"); shift; done
  if [ $# -gt 0 ]; then shift; extra=("$@"); fi
  if [ -f runs/$name/done ]; then log "$name skipped (done)"; return 0; fi
  cfg "${configs[@]}"
  if [ -f $last ]; then resume=(--ckpt_path $last); log "$name resumes from $last"; else log "$name starts"; fi
  step $name $FCBV fit "${CFG[@]}" "${TRAIN[@]}" "${extra[@]}" "${resume[@]}"
  touch runs/$name/done; log "$name done"
}
collect() {  # NAME CONFIG... [-- EXTRA...]: a collection into data/paper/NAME, unless made here (a killed one continues)
  local name=$1; shift
  local configs=() extra=()
  while [ $# -gt 0 ] && [ "$1" != -- ]; do configs+=("$1"); shift; done
  if [ $# -gt 0 ]; then shift; extra=("$@"); fi
  if made $name; then return 0; fi
  cfg "${configs[@]}"; log "data/paper/$name: collecting"
  step $name $FCBV collect "${CFG[@]}" "${COLLECT[@]}" "${extra[@]}" "${COLLECT_X[@]}"
  $FCBV data info data/paper/$name > $P/logs/$name-info.txt 2>&1 || true
  mkdir -p $P/made; touch $P/made/$name; log "data/paper/$name: made ($(head -1 $P/logs/$name-info.txt))"
}
oracle() { collect oracle collect/paper-oracle.yaml; }
self_supervised() {
  if made self_supervised; then return 0; fi
  need $ORACLE/done "the round-1 model: stage fit"
  collect self_supervised collect/paper-self-supervised.yaml -- "${MODEL[@]}"
}
relabelled() {
  if made relabelled; then return 0; fi
  self_supervised
  cfg collect/paper-relabel.yaml; log "data/paper/relabelled: re-labelling"
  step relabelled $FCBV data relabel "${CFG[@]}" "${RELABEL[@]}" "${RELABEL_X[@]}"
  $FCBV data info data/paper/relabelled > $P/logs/relabelled-info.txt 2>&1 || true
  mkdir -p $P/made; touch $P/made/relabelled; log "data/paper/relabelled: made ($(head -1 $P/logs/relabelled-info.txt))"
}
oracle_x4() {
  if made oracle-x4; then return 0; fi
  oracle
  if [ ! -d data/paper/oracle-x4 ]; then  # its first 1,300 are the oracle's (a collection continues its folder)
    rm -rf data/paper/oracle-x4.copy; cp -r data/paper/oracle data/paper/oracle-x4.copy; mv data/paper/oracle-x4.copy data/paper/oracle-x4
  fi
  collect oracle-x4 collect/paper-oracle.yaml collect/paper-oracle-x4.yaml
}

features() {
  if stage_done features; then log "features skipped (runs/f_feat.pt)"; return 0; fi
  if [ ! -f $P/made/pools ]; then
    cfg data/pools-drag-train.yaml; log "data/pools-drag/train: building"
    step pools $FCBV data pools "${CFG[@]}" "${POOL[@]}" "${POOL_X[@]}"
    mkdir -p $P/made; touch $P/made/pools
  fi
  fit pretrain-paper pretrain.yaml pretrain-drag.yaml pretrain-paper.yaml -- "${PRETRAIN_X[@]}"
  step features-export $FCBV features export --ckpt runs/pretrain-paper/checkpoints/last.ckpt --out runs/f_feat.pt
  log "features done (runs/f_feat.pt)"
}
data() {
  if stage_done data; then log "data skipped ($(made oracle && echo made here || echo no stage left needs it))"; return 0; fi
  oracle
}
fit_stage() {
  if stage_done fit; then log "fit skipped (done)"; return 0; fi
  need runs/f_feat.pt "stage features"; oracle
  fit fcbv-paper-oracle fcbv.yaml fcbv-paper-oracle.yaml -- "${FIT_X[@]}"
}
round2() {
  if stage_done round2; then log "round2 skipped ($(made self_supervised && echo made here || echo round3 is done))"; return 0; fi
  self_supervised
}
round3() {
  if stage_done round3; then log "round3 skipped (done)"; return 0; fi
  need runs/f_feat.pt "stage features"; oracle; relabelled
  local pids=()
  if [ "$SIM_SF" = 1 ] && [ "$JOBS" -gt 1 ]; then
    fit sim-sf-paper-relabelled sim-sf.yaml sim-sf-paper-relabelled.yaml -- "${FIT_X[@]}" & pids+=($!)
  fi
  fit fcbv-paper-relabelled fcbv.yaml fcbv-paper-relabelled.yaml -- "${FIT_X[@]}"
  if [ "$SIM_SF" = 1 ]; then
    if [ ${#pids[@]} -gt 0 ]; then wait "${pids[0]}"; else fit sim-sf-paper-relabelled sim-sf.yaml sim-sf-paper-relabelled.yaml -- "${FIT_X[@]}"; fi
  fi
}
x4() {
  if stage_done x4; then log "x4 skipped (done)"; return 0; fi
  need runs/f_feat.pt "stage features"; oracle_x4
  fit fcbv-paper-oracle-x4 fcbv.yaml fcbv-paper-oracle-x4.yaml -- "${FIT_X[@]}"
}
eval_stage() {
  if stage_done eval; then log "eval skipped (done: $EVAL_OUT)"; return 0; fi
  need $FINAL/done "stage round3"; need $X4/done "stage x4"; need runs/f_feat.pt "stage features"
  [ "$SIM_SF" = 0 ] || need $SIMSF/done "stage round3 (Sim-SF)"
  local configs; read -ra configs <<< "$(eval_configs)"; cfg "${configs[@]}"
  log "eval starts (${configs[*]})"
  step eval $FCBV evaluate "${CFG[@]}" "${EVAL[@]}" "${EVAL_X[@]}"
  mkdir -p $P/done; eval_configs > $P/done/eval; log "eval done ($EVAL_OUT/table.md)"
}
export_stage() {
  if stage_done export; then log "export skipped (done: $EXPORT_OUT)"; return 0; fi
  need $FINAL/done "stage round3"
  step export $FCBV export --ckpt $FINAL/checkpoints/last.ckpt --out $EXPORT_OUT
  mkdir -p $P/done; touch $P/done/export; log "export done ($EXPORT_OUT)"
}
trained_config() { find "$1" -maxdepth 2 -name config.yaml -print -quit; }  # what fcbv fit saved beside the run
zoo() {
  if stage_done zoo; then log "zoo skipped (done: $ZOO_MANIFEST)"; return 0; fi
  need $P/done/eval "stage eval"
  local name run method
  mkdir -p "$(dirname "$ZOO_MANIFEST")"; : > $P/zoo-added
  for spec in "$ZOO_NAME:$FINAL:FCBV-Net" "$ZOO_NAME-oracle-x4:$X4:FCBV-Net oracle 5200"; do
    IFS=: read -r name run method <<< "$spec"
    step zoo-$name $FCBV zoo add --ckpt $run/checkpoints/last.ckpt --name "$name" --config "$(trained_config $run)" \
      --metrics $EVAL_OUT/results.json --method "$method" --num_points 10000 --manifest "$ZOO_MANIFEST" \
      --description "FCBV-Net at paper scale (scripts/paper_scale.sh, $(basename $run)), its 100th epoch; evaluated as \"$method\" in $EVAL_OUT"
    echo "$name" >> $P/zoo-added
  done
  mkdir -p $P/done; touch $P/done/zoo; log "zoo done ($ZOO_MANIFEST: $(tr '\n' ' ' < $P/zoo-added))"
}

run_stages() {
  local s
  for s in $STAGES; do [[ " $ALL_STAGES " == *" $s "* ]] || { echo "paper_scale: unknown stage $s (stages: $ALL_STAGES)" >&2; exit 2; }; done
  log "run: STAGES=\"$STAGES\" DEVICE=$DEVICE SIM_SF=$SIM_SF"
  if [ -n "${CARRY:-}" ]; then
    if [ -f "$CARRY/SHA256SUMS" ]; then restore "$CARRY"; else log "restore: nothing saved in $CARRY yet"; fi
  fi
  for s in $ALL_STAGES; do
    has $s || continue
    case $s in fit) fit_stage ;; eval) eval_stage ;; export) export_stage ;; *) $s ;; esac
  done
  log "run: finished"
}

# ---------------------------------------------------------------- carrying state between machines
carried() {  # the files the stages not yet done still need; finished runs' checkpoints get a ":finished" tail
  local run needed
  if stage_done features; then
    [ -f $ORACLE/checkpoints/last.ckpt ] || [ -f $X4/checkpoints/last.ckpt ] || [ -f $FINAL/checkpoints/last.ckpt ] \
      || echo runs/f_feat.pt  # else `restore` exports it again from an FCBV-Net checkpoint (each holds it)
  elif [ -f runs/pretrain-paper/checkpoints/last.ckpt ]; then echo runs/pretrain-paper/checkpoints/last.ckpt
  fi
  for run in $ORACLE $X4 $FINAL $SIMSF; do
    case $run in
      $ORACLE) needed=$(stage_done round3 || echo yes) ;;          # round 2's collection, made again in each window
      *) needed=yes ;;
    esac
    if [ -n "$needed" ] && [ -f $run/checkpoints/last.ckpt ]; then
      if [ -f $run/done ]; then echo $run/checkpoints/last.ckpt:finished; else echo $run/checkpoints/last.ckpt; fi
      local config; config=$(trained_config $run); [ -z "$config" ] || echo "$config"
    fi
    [ ! -f $run/done ] || echo $run/done  # a finished run stays finished, also where its model is no longer needed
  done
  for f in $P/stages.log $P/done/eval $EVAL_OUT/table.md $EVAL_OUT/results.json \
           $EVAL_OUT/results.csv $EVAL_OUT/diagnostics.md; do
    [ -f $f ] && echo $f
  done
  return 0
}
save() {  # DIR
  local out=${1:?save DIR}; local paths=() finished=() limit=$(( ${CARRY_MAX_MIB:-60} * 1048576 )) item path behind=none
  while read -r item; do
    path=${item%:finished}
    [[ $path == "$behind"/* ]] && continue  # a run whose checkpoint stays behind leaves its done file too
    if [ "$(stat -c %s "$path")" -gt "$limit" ]; then
      behind=${path%/checkpoints/*}
      log "save: $path left behind ($(( $(stat -c %s "$path") / 1048576 )) MiB: over CARRY_MAX_MIB=${CARRY_MAX_MIB:-60}; it cannot travel, so $behind trains again where it is needed)"
      continue
    fi
    paths+=("$path"); [ "$item" = "$path" ] || finished+=(--finished "$path")
  done < <(carried)
  [ ${#paths[@]} -gt 0 ] || { log "save: nothing to carry yet"; return 0; }
  $PYTHON "$ROOT/scripts/carry.py" pack "$out" "${finished[@]}" --optimizer-mib "${CARRY_OPTIMIZER_MIB:-20}" \
    --part-mib "${CARRY_PART_MIB:-15}" "${paths[@]}"
  log "save: ${#paths[@]} files into $out"
}
restore() {  # DIR
  local from=${1:?restore DIR} ckpt
  [ -f "$from/SHA256SUMS" ] || { log "restore: $from holds no saved state (no SHA256SUMS)"; exit 1; }
  [ ! -f $P/stages.log ] || mv $P/stages.log $P/stages.log.here  # the saved history first, then this machine's lines
  $PYTHON "$ROOT/scripts/carry.py" unpack "$from"
  if [ -f $P/stages.log.here ]; then cat $P/stages.log.here >> $P/stages.log; rm $P/stages.log.here; fi
  if [ ! -f runs/f_feat.pt ]; then
    for ckpt in $FINAL $X4 $ORACLE; do
      [ -f $ckpt/checkpoints/last.ckpt ] || continue
      step features-export $FCBV features export --ckpt $ckpt/checkpoints/last.ckpt --out runs/f_feat.pt
      log "restore: runs/f_feat.pt exported again from $ckpt/checkpoints/last.ckpt"; break
    done
  fi
  log "restore: from $from"
}

# ---------------------------------------------------------------- background runs
running() { [ -f $P/pid ] && [ ! -f $P/rc ] && kill -0 "$(cat $P/pid)" 2>/dev/null; }
background() {
  mkdir -p $P
  if running; then echo "paper_scale: already running (pid $(cat $P/pid)); follow it with: bash $0 poll"; return 1; fi
  rm -f $P/rc $P/pid
  setsid nohup bash "$SELF" _child > $P/log 2>&1 < /dev/null &
  local i; for i in $(seq 50); do [ -f $P/pid ] && break; sleep 0.1; done
  echo "paper_scale: started in the background (pid $(cat $P/pid 2>/dev/null || echo '?'), log $P/log); follow it with: bash $0 poll [SECONDS]"
}
child() {  # the background run: `run` in a shell of its own (so set -e holds there), its exit code kept
  echo $$ > $P/pid
  local rc=0
  bash "$SELF" run || rc=$?
  echo $rc > $P/rc
  exit $rc
}
progress() {  # the running steps' last log lines and the epochs their runs reached
  local f run epoch
  for f in $(ls -t $P/logs/*.log 2>/dev/null | head -${JOBS}); do
    echo "  $f: $(tail -c 4000 "$f" | tr '\r' '\n' | grep -v -i -e '^\s*$' -e 'warn' | tail -1 | cut -c1-200)"
  done
  for run in runs/pretrain-paper $ORACLE $X4 $FINAL $SIMSF; do
    [ -f $run/csv/metrics.csv ] && [ ! -f $run/done ] || continue
    epoch=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "epoch") c = i; next } c && $c != "" { e = $c } END { print e }' $run/csv/metrics.csv)
    echo "  $run: epoch ${epoch:-?} logged"
  done
}
poll() {  # [SECONDS]
  local limit=${1:-540} every=${POLL_EVERY:-30} start=$SECONDS seen=0 lines
  [ -f $P/pid ] || { echo "paper_scale: no background run here ($P/pid)"; return 1; }
  if [ -f $P/stages.log ]; then  # from the latest run's first line
    seen=$(grep -n ' run: STAGES=' $P/stages.log | tail -1 | cut -d: -f1 || true); seen=$(( ${seen:-1} - 1 ))
  fi
  while :; do
    if [ -f $P/stages.log ]; then
      lines=$(wc -l < $P/stages.log)
      [ "$lines" -gt "$seen" ] && tail -n +$((seen + 1)) $P/stages.log | head -n $((lines - seen))
      seen=$lines
    fi
    if ! running; then
      local rc; rc=$(cat $P/rc 2>/dev/null || echo 1)
      [ "$rc" = 0 ] || tail -20 $P/log
      echo "paper_scale: the background run ended (exit $rc)"; return "$rc"
    fi
    if [ $((SECONDS - start)) -ge "$limit" ]; then
      progress; echo "paper_scale: still running (pid $(cat $P/pid)) after ${limit} s; poll again"; return 99
    fi
    progress
    sleep "$(( every < limit - (SECONDS - start) ? every : limit - (SECONDS - start) ))"
  done
}
stop() {
  if running; then
    kill -TERM -- "-$(cat $P/pid)"; echo 143 > $P/rc; log "stopped the background run (process group $(cat $P/pid))"
  else echo "paper_scale: no background run is running"; fi
}
status() {
  local s
  for s in $ALL_STAGES; do
    if stage_done $s; then echo "$s: done"; elif has $s; then echo "$s: to do"; else echo "$s: not selected"; fi
  done
  if running; then echo "running: pid $(cat $P/pid) (bash $0 poll)"; fi
  echo "save would carry:"; carried | sed 's/^/  /'
}

mkdir -p runs
MODE=${1:-run}; [ $# -gt 0 ] && shift
case $MODE in
  run) run_stages ;;
  background) background ;;
  _child) child ;;
  poll) poll "$@" ;;
  status) status ;;
  stop) stop ;;
  save) save "$@" ;;
  restore) restore "$@" ;;
  *) echo "usage: bash $0 [run|background|poll [SECONDS]|status|stop|save DIR|restore DIR]" >&2; exit 2 ;;
esac
