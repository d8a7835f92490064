#!/usr/bin/env bash
# Does FCBV-Net at CPU scale gain from more data (docs/training.md, "More data")? Every stage skips
# what is done, so a killed run, started again, continues.
#   data:  the oracle's 1,300 (configs/collect/cpu-oracle.yaml), extended in a copy to 5,200
#          (cpu-oracle-x4.yaml); a self-supervised round of 1,600 by the zoo's fcbv-cpu v6
#          (cpu-self-supervised-v6.yaml)
#   fit:   FCBV-Net on 1,300, on 5,200 and on 5,200 + the round (8 epochs each); Sim-SF on the last
#          (configs/sim-sf-cpu-x4-self-supervised.yaml) is fitted apart
#   eval:  configs/eval/data-scale.yaml on validation starts (seed 1) and on the CPU table's (seed 0)
# Needs runs/f_feat-cpu.pt, the F_feat of v6: fcbv features export --ckpt checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt --out runs/f_feat-cpu.pt
# Usage: [DEVICE=cpu|cuda:0] [STAGES="data fit eval"] [JOBS=1] [WORKERS=2] [SELF_SUPERVISED=1] [X8=0] bash examples/data_scale.sh
#   SELF_SUPERVISED=0 leaves out the self-supervised round and its model (a short GPU window).
#   X8=1 also extends the 5,200 to 10,400 (configs/collect/cpu-oracle-x8.yaml) and fits FCBV-Net on
#   them (configs/fcbv-cpu-x8.yaml) and Sim-SF on the 5,200 (configs/sim-sf-cpu-x4.yaml); the
#   evaluation is then configs/eval/data-scale-x8.yaml.
#   SEEDS="1 2" also fits FCBV-Net on the 1,300 and on the 5,200 with those seeds
#   (configs/fcbv-cpu-seed<k>.yaml, fcbv-cpu-x4-seed<k>.yaml): the spread of training beside the
#   gain of data; evaluate them with EVAL_CONFIG=configs/eval/data-scale-seeds.yaml.
#   EVAL_CONFIG=... evaluates another config in the eval stage (both seeds, as above); TRIALS=60
#   runs that many trials per method instead of the config's 20.
#   On 2 CPU cores this takes days (Sim-SF alone trains for hours); on one H100 or H200 the data and fits take about 10 minutes
#   (DEVICE=cuda:0 JOBS=3 WORKERS=4 STAGES="data fit"), and the evaluation on 2 CPU cores about 20 (the CPU's
#   simulator is deterministic, so its starts are the CPU-scale table's).
set -euo pipefail
DEVICE=${DEVICE:-cpu}; FCBV=${FCBV:-fcbv}; STAGES=${STAGES:-data fit eval}; JOBS=${JOBS:-1}; WORKERS=${WORKERS:-2}
SELF_SUPERVISED=${SELF_SUPERVISED:-1}; X8=${X8:-0}; SEEDS=${SEEDS:-}
DEFAULT_EVAL=configs/eval/data-scale.yaml; [ "$X8" = 1 ] && DEFAULT_EVAL=configs/eval/data-scale-x8.yaml
EVAL_CONFIG=${EVAL_CONFIG:-$DEFAULT_EVAL}; TRIALS=${TRIALS:-}
EVAL_OUT=runs/eval-$(basename "$EVAL_CONFIG" .yaml)   # the config's own out
if [ "$DEVICE" = cpu ]; then
  TRAIN=(--trainer.accelerator cpu); SIM=(--collect.workers "$WORKERS"); EVAL=()
else  # a GPU simulates many garments in one batch
  TRAIN=(--trainer.accelerator gpu --trainer.devices 1 --trainer.enable_progress_bar false --data.init_args.num_workers 3)
  SIM=(--collect.batch_size 64 --collect.device "$DEVICE" --collect.model_device "$DEVICE")
  EVAL=(--evaluate.batch_size 20 --evaluate.workers 1 --evaluate.device "$DEVICE" --evaluate.model_device "$DEVICE")
fi
has() { [[ " $STAGES " == *" $1 "* ]]; }
stamp() { echo "$1 done $(date -u +%H:%M:%S)" | tee -a runs/data-scale.log; }
mkdir -p runs
[ -f runs/f_feat-cpu.pt ] || $FCBV features export --ckpt checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt --out runs/f_feat-cpu.pt

fit() {  # NAME CONFIG...: one model, unless it finished (each config names its run folder); a killed fit resumes
  local name=$1; shift
  [ -f runs/$name/done ] && return 0
  local configs=() resume=(); for c in "$@"; do configs+=(--config "$c"); done
  [ -f runs/$name/checkpoints/last.ckpt ] && resume=(--ckpt_path runs/$name/checkpoints/last.ckpt)
  $FCBV fit "${configs[@]}" "${TRAIN[@]}" "${resume[@]}" > runs/$name.log 2>&1 || { tail -20 runs/$name.log; return 1; }
  touch runs/$name/done; stamp "$name"
}
collect() {  # LOG CONFIG...: one collection (a finished one returns at once)
  local log=$1; shift
  local configs=(); for c in "$@"; do configs+=(--config "$c"); done
  $FCBV collect "${configs[@]}" "${SIM[@]}" --collect.workers "$WORKERS" > runs/$log.log 2>&1 || { tail -20 runs/$log.log; return 1; }
  stamp "$log"
}
# The stages overlap where one does not need the other (JOBS > 1): FCBV-Net on the oracle's 1,300
# trains while the larger sets are collected.
pids=()
later() { if [ "$JOBS" -gt 1 ]; then "$@" & pids+=($!); else "$@"; fi; }
if has data; then
  # the first collection compiles the simulator's kernels alone
  WORKERS=1 collect oracle configs/collect/cpu-oracle.yaml
  [ -d data/cpu/oracle-x4 ] || { cp -r data/cpu/oracle data/cpu/oracle-x4.tmp && mv data/cpu/oracle-x4.tmp data/cpu/oracle-x4; }
fi
if has fit; then later fit fcbv-cpu configs/fcbv-cpu.yaml; fi
if has data; then
  if [ "$SELF_SUPERVISED" = 1 ]; then
    later collect oracle-x4 configs/collect/cpu-oracle.yaml configs/collect/cpu-oracle-x4.yaml
    collect self-supervised-v6 configs/collect/cpu-self-supervised.yaml configs/collect/cpu-self-supervised-v6.yaml
    if [ "$JOBS" -gt 1 ]; then wait "${pids[-1]}"; unset 'pids[-1]'; fi  # the 5,200
  else
    collect oracle-x4 configs/collect/cpu-oracle.yaml configs/collect/cpu-oracle-x4.yaml
  fi
fi
if has fit; then
  later fit fcbv-cpu-x4 configs/fcbv-cpu.yaml configs/fcbv-cpu-x4.yaml
  [ "$SELF_SUPERVISED" = 1 ] && later fit fcbv-cpu-x4-self-supervised configs/fcbv-cpu.yaml configs/fcbv-cpu-x4-self-supervised.yaml
  [ "$X8" = 1 ] && later fit sim-sf-cpu-x4 configs/sim-sf-cpu.yaml configs/sim-sf-cpu-x4.yaml
  for k in $SEEDS; do
    later fit fcbv-cpu-s$k configs/fcbv-cpu.yaml configs/fcbv-cpu-seed$k.yaml
    later fit fcbv-cpu-x4-s$k configs/fcbv-cpu.yaml configs/fcbv-cpu-x4.yaml configs/fcbv-cpu-x4-seed$k.yaml
  done
fi
if [ "$X8" = 1 ]; then  # the 10,400 are collected while the fits above train
  if has data; then
    [ -d data/cpu/oracle-x8 ] || { cp -r data/cpu/oracle-x4 data/cpu/oracle-x8.tmp && mv data/cpu/oracle-x8.tmp data/cpu/oracle-x8; }
    collect oracle-x8 configs/collect/cpu-oracle.yaml configs/collect/cpu-oracle-x8.yaml
  fi
  if has fit; then later fit fcbv-cpu-x8 configs/fcbv-cpu.yaml configs/fcbv-cpu-x8.yaml; fi
fi
if has fit; then for pid in "${pids[@]}"; do wait "$pid"; done; fi
if has data; then for d in data/cpu/oracle data/cpu/oracle-x4 data/cpu/oracle-x8 data/cpu/self_supervised-v6; do
  [ -d $d ] && $FCBV data info $d > runs/info-$(basename $d).txt; done; fi

if has eval; then
  pids=(); [ -n "$TRIALS" ] && EVAL+=(--evaluate.trials "$TRIALS")
  later $FCBV evaluate --config "$EVAL_CONFIG" --evaluate.seed 1 --evaluate.out "$EVAL_OUT-validation" \
    "${EVAL[@]}" > runs/eval-validation.log 2>&1
  $FCBV evaluate --config "$EVAL_CONFIG" --evaluate.out "$EVAL_OUT" "${EVAL[@]}" > runs/eval.log 2>&1
  for pid in "${pids[@]}"; do wait "$pid"; done
  stamp eval
fi
