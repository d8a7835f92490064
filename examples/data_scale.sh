#!/usr/bin/env bash
# Does FCBV-Net at CPU scale gain from more data (docs/training.md, "More data")? Every stage skips
# what is done, so a killed run, started again, continues.
#   data:  the oracle's 1,300 (configs/collect/cpu-oracle.yaml), extended in a copy to 5,200
#          (cpu-oracle-x4.yaml); a self-supervised round of 1,600 by the zoo's fcbv-cpu v6
#          (cpu-self-supervised-v6.yaml) and 512 oracle re-labels of its states (cpu-relabel-v6.yaml)
#   fit:   FCBV-Net on 1,300, on 5,200 and on 5,200 + the round; Sim-SF on the last (8 epochs each)
#   eval:  configs/eval/data-scale.yaml on validation starts (seed 1) and on the CPU table's (seed 0)
# Needs runs/f_feat-cpu.pt, the F_feat of v6: fcbv features export --ckpt checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt --out runs/f_feat-cpu.pt
# Usage: [DEVICE=cpu|cuda:0] [STAGES="data fit eval"] [JOBS=1] [WORKERS=2] bash examples/data_scale.sh
#   On 2 CPU cores this takes days (Sim-SF alone trains for hours); on one H100 about 15 minutes
#   (DEVICE=cuda:0 JOBS=4 WORKERS=4).
set -euo pipefail
DEVICE=${DEVICE:-cpu}; FCBV=${FCBV:-fcbv}; STAGES=${STAGES:-data fit eval}; JOBS=${JOBS:-1}; WORKERS=${WORKERS:-2}
if [ "$DEVICE" = cpu ]; then
  TRAIN=(--trainer.accelerator cpu); SIM=(--collect.workers "$WORKERS"); RELABEL=(); EVAL=()
else  # a GPU simulates many garments in one batch
  TRAIN=(--trainer.accelerator gpu --trainer.devices 1 --trainer.enable_progress_bar false --data.init_args.num_workers 3)
  SIM=(--collect.batch_size 64 --collect.device "$DEVICE" --collect.model_device "$DEVICE")
  RELABEL=(--relabel.batch_size 64 --relabel.device "$DEVICE")
  EVAL=(--evaluate.batch_size 20 --evaluate.workers 1 --evaluate.device "$DEVICE" --evaluate.model_device "$DEVICE")
fi
has() { [[ " $STAGES " == *" $1 "* ]]; }
stamp() { echo "$1 done $(date -u +%H:%M:%S)" | tee -a runs/data-scale.log; }
mkdir -p runs
[ -f runs/f_feat-cpu.pt ] || $FCBV features export --ckpt checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt --out runs/f_feat-cpu.pt

if has data; then
  # the first collection compiles the simulator's kernels alone; the next ones run side by side
  $FCBV collect --config configs/collect/cpu-oracle.yaml "${SIM[@]}" --collect.workers 1 > runs/oracle.log 2>&1
  stamp oracle
  [ -d data/cpu/oracle-x4 ] || cp -r data/cpu/oracle data/cpu/oracle-x4
  $FCBV collect --config configs/collect/cpu-oracle.yaml --config configs/collect/cpu-oracle-x4.yaml "${SIM[@]}" \
    --collect.workers "$WORKERS" > runs/oracle-x4.log 2>&1 & x4=$!
  $FCBV collect --config configs/collect/cpu-self-supervised.yaml --config configs/collect/cpu-self-supervised-v6.yaml \
    "${SIM[@]}" --collect.workers "$WORKERS" > runs/self-supervised-v6.log 2>&1
  stamp self-supervised-v6
  $FCBV data relabel --config configs/collect/cpu-relabel.yaml --config configs/collect/cpu-relabel-v6.yaml "${RELABEL[@]}" \
    > runs/relabel-v6.log 2>&1
  stamp relabel-v6
  wait $x4; stamp oracle-x4
  for d in oracle oracle-x4 self_supervised-v6 relabelled-v6; do $FCBV data info data/cpu/$d > runs/info-$d.txt; done
fi

fit() {  # NAME CONFIG...: one model, unless its last epoch's checkpoint exists (each config names its run folder)
  local name=$1; shift
  [ -f runs/$name/done ] && return 0
  local configs=() resume=(); for c in "$@"; do configs+=(--config "$c"); done
  [ -f runs/$name/checkpoints/last.ckpt ] && resume=(--ckpt_path runs/$name/checkpoints/last.ckpt)
  $FCBV fit "${configs[@]}" "${TRAIN[@]}" "${resume[@]}" > runs/$name.log 2>&1 || { tail -20 runs/$name.log; return 1; }
  touch runs/$name/done; stamp "$name"
}
if has fit; then
  specs=("fcbv-cpu-x4-rounds configs/fcbv-cpu.yaml configs/fcbv-cpu-x4-rounds.yaml"
         "sim-sf-cpu-x4-rounds configs/sim-sf-cpu.yaml configs/sim-sf-cpu-x4-rounds.yaml"
         "fcbv-cpu-x4 configs/fcbv-cpu.yaml configs/fcbv-cpu-x4.yaml"
         "fcbv-cpu configs/fcbv-cpu.yaml")
  pids=()
  for spec in "${specs[@]}"; do
    # shellcheck disable=SC2086
    fit $spec & pids+=($!)
    if [ "${#pids[@]}" -ge "$JOBS" ]; then wait "${pids[0]}"; pids=("${pids[@]:1}"); fi
  done
  for pid in "${pids[@]}"; do wait "$pid"; done
fi

if has eval; then
  $FCBV evaluate --config configs/eval/data-scale.yaml --evaluate.seed 1 --evaluate.out runs/eval-data-scale-validation "${EVAL[@]}"
  stamp eval-validation
  $FCBV evaluate --config configs/eval/data-scale.yaml "${EVAL[@]}"
  stamp eval
fi
