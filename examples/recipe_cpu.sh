#!/usr/bin/env bash
# The CPU-scale recipe end to end (docs/training.md). Every stage skips what is already done, so a
# killed run, started again, continues where it stopped.
#   features: F_feat on drag-only self-play pools, two pre-training stages   -> runs/f_feat-cpu.pt
#   data:     oracle transitions (configs/collect/cpu-oracle.yaml)            -> data/cpu/oracle
#   fit:      FCBV-Net (8 and 14 epochs), its two ablations (random-init F_feat, xyz only) and
#             Sim-SF, all on the same transitions                             -> runs/*/best.ckpt
#   eval:     every method on identical seeded starts (configs/eval/oracle-data-cpu.yaml) -> runs/eval-cpu
#   round2:   the paper's self-supervised round: the 14-epoch model collects 400 transitions
#             (configs/collect/cpu-self-supervised.yaml), FCBV-Net and Sim-SF are fitted again on
#             oracle + round 2, and evaluated (configs/eval/self-supervised-cpu.yaml) -> runs/eval-self-supervised-cpu
#   round3:   the paper's re-labels: the oracle's actions in 64 % of round 2's states
#             (configs/collect/cpu-relabel.yaml); a second self-supervised round by the round-2
#             model (configs/collect/cpu-self-supervised-2.yaml, our addition); FCBV-Net and Sim-SF
#             fitted on oracle + round 2 + re-labels, FCBV-Net also with the second round; all
#             evaluated with UGM-PolicyTransfer, random and the oracle (configs/eval/relabelled-cpu.yaml)
#             -> runs/eval-relabelled-cpu. On 2 CPU cores this stage takes hours (the re-labels
#             replay each state's episode; Sim-SF trains slowly); on one H100 11.4 minutes.
#   table:    the CPU-scale table (configs/eval/cpu.yaml): the zoo's fcbv-cpu v6 (the round-3
#             recipe) against Sim-SF fitted on the same transitions in round3, UGM-PolicyTransfer,
#             random actions and the oracle -> runs/eval-cpu
# Usage: [DEVICE=cpu|cuda:0] [STAGES="features data fit eval round2 round3 table"] [JOBS=1] bash examples/recipe_cpu.sh
#   DEVICE=cuda:0 runs the same CPU-scale models on one GPU (simulation and training); JOBS=5 fits
#   the five models side by side (on a GPU they are launch-bound, so they overlap well).
#   FEATURE_STAGES=1 stops F_feat after its first (drag-only) stage, for a short GPU window.
#   POOL_ARGS, PRETRAIN_ARGS, COLLECT_ARGS, FIT_ARGS, EVAL_ARGS (env) are appended to the stage's
#   commands (e.g. COLLECT_ARGS="--collect.target 200" for a quick run).
set -euo pipefail
DEVICE=${DEVICE:-cpu}; FCBV=${FCBV:-fcbv}; STAGES=${STAGES:-features data fit eval round2 round3 table}; JOBS=${JOBS:-1}
FEATURE_STAGES=${FEATURE_STAGES:-2}
if [ "$DEVICE" = cpu ]; then
  TRAIN=(--trainer.accelerator cpu); POOL=(); COLLECT=(); EVAL=(); RELABEL=()
else  # a GPU simulates many garments in one batch
  TRAIN=(--trainer.accelerator gpu --trainer.devices 1 --trainer.enable_progress_bar false)
  POOL=(--pools.batch_size 72); COLLECT=(--collect.batch_size 64 --collect.workers 1); EVAL=(--evaluate.batch_size 20 --evaluate.workers 1)
  RELABEL=(--relabel.batch_size 64)
fi
read -ra POOL_ARGS <<< "${POOL_ARGS:-}"; read -ra PRETRAIN_ARGS <<< "${PRETRAIN_ARGS:-}"
read -ra COLLECT_ARGS <<< "${COLLECT_ARGS:-}"; read -ra FIT_ARGS <<< "${FIT_ARGS:-}"; read -ra EVAL_ARGS <<< "${EVAL_ARGS:-}"
has() { [[ " $STAGES " == *" $1 "* ]]; }
best() { ls -t $(find "$1" -name best.ckpt) | head -1; }  # the lowest validation loss of a run

features() {
  [ -f data/pools-cpu-drag/train/pool.json ] || \
    $FCBV data pools --config configs/data/pools-cpu-drag-train.yaml --pools.device "$DEVICE" "${POOL[@]}" "${POOL_ARGS[@]}"
  if [ ! -f runs/f_feat-cpu-drag.pt ]; then
    rm -rf runs/pretrain-cpu-drag
    $FCBV fit --config configs/pretrain-cpu.yaml --config configs/pretrain-cpu-drag.yaml "${TRAIN[@]}" "${PRETRAIN_ARGS[@]}"
    $FCBV features export --ckpt "$(best runs/pretrain-cpu-drag)" --out runs/f_feat-cpu-drag.pt
  fi
  if [ "$FEATURE_STAGES" = 1 ]; then cp runs/f_feat-cpu-drag.pt runs/f_feat-cpu.pt; return 0; fi
  rm -rf runs/pretrain-cpu-drag-2
  $FCBV fit --config configs/pretrain-cpu.yaml --config configs/pretrain-cpu-drag.yaml \
    --config configs/pretrain-cpu-drag-2.yaml "${TRAIN[@]}" "${PRETRAIN_ARGS[@]}"
  $FCBV features export --ckpt "$(best runs/pretrain-cpu-drag-2)" --out runs/f_feat-cpu.pt
}
data() {
  $FCBV collect --config configs/collect/cpu-oracle.yaml --collect.device "$DEVICE" "${COLLECT[@]}" "${COLLECT_ARGS[@]}"
  $FCBV data info data/cpu/oracle
}
mkdir -p runs
pending=()  # with JOBS > 1, F_feat pre-trains while the oracle data is collected (neither needs the other)
if has features && [ ! -f runs/f_feat-cpu.pt ]; then
  if [ "$JOBS" -gt 1 ]; then features > runs/features.log 2>&1 & pending+=($!); else features; fi
fi
if has data; then data; fi
for pid in "${pending[@]}"; do wait "$pid" || { tail -20 runs/features.log; exit 1; }; done

fit() {  # NAME CONFIG...: one model, unless its checkpoint exists (each config names its run folder)
  local name=$1; shift
  [ -f runs/$name/best.ckpt ] && return 0
  rm -rf runs/$name/checkpoints
  local configs=(); for c in "$@"; do configs+=(--config "$c"); done
  $FCBV fit "${configs[@]}" "${TRAIN[@]}" "${FIT_ARGS[@]}" > runs/$name.log 2>&1 || { tail -20 runs/$name.log; return 1; }
  cp runs/$name/checkpoints/best.ckpt runs/$name/best.ckpt
}
fit_all() {  # "NAME CONFIG..." ...: the models, JOBS at a time
  local pids=() spec pid
  for spec in "$@"; do
    # shellcheck disable=SC2086
    fit $spec & pids+=($!)
    if [ "${#pids[@]}" -ge "$JOBS" ]; then wait "${pids[0]}"; pids=("${pids[@]:1}"); fi
  done
  for pid in "${pids[@]}"; do wait "$pid"; done
}
if has fit; then
  models=(
    "fcbv-cpu configs/fcbv-cpu.yaml"
    "fcbv-cpu-long configs/fcbv-cpu.yaml configs/fcbv-cpu-long.yaml"
    "fcbv-cpu-random configs/fcbv-cpu.yaml configs/fcbv-cpu-random.yaml"
    "fcbv-cpu-xyz configs/fcbv-cpu.yaml configs/fcbv-cpu-xyz.yaml"
    "sim-sf-cpu configs/sim-sf-cpu.yaml"
  )
  fit_all "${models[@]}"
fi

if has eval; then
  $FCBV evaluate --config configs/eval/oracle-data-cpu.yaml --evaluate.device "$DEVICE" --evaluate.model_device "$DEVICE" "${EVAL[@]}" "${EVAL_ARGS[@]}"
fi

if has round2; then
  $FCBV collect --config configs/collect/cpu-self-supervised.yaml --collect.device "$DEVICE" --collect.model_device "$DEVICE" \
    "${COLLECT[@]}" "${COLLECT_ARGS[@]}"
  $FCBV data info data/cpu/self_supervised
  fit fcbv-cpu-self-supervised configs/fcbv-cpu.yaml configs/fcbv-cpu-self-supervised.yaml & pids=($!)
  [ "$JOBS" -gt 1 ] || wait "${pids[0]}"
  fit sim-sf-cpu-self-supervised configs/sim-sf-cpu.yaml configs/sim-sf-cpu-self-supervised.yaml
  wait "${pids[0]}"
  $FCBV evaluate --config configs/eval/self-supervised-cpu.yaml --evaluate.device "$DEVICE" --evaluate.model_device "$DEVICE" \
    "${EVAL[@]}" "${EVAL_ARGS[@]}"
fi

if has round3; then
  $FCBV data relabel --config configs/collect/cpu-relabel.yaml --relabel.device "$DEVICE" "${RELABEL[@]}"
  $FCBV collect --config configs/collect/cpu-self-supervised-2.yaml --collect.device "$DEVICE" --collect.model_device "$DEVICE" \
    "${COLLECT[@]}" "${COLLECT_ARGS[@]}"
  models=(
    "fcbv-cpu-relabelled configs/fcbv-cpu.yaml configs/fcbv-cpu-relabelled.yaml"
    "fcbv-cpu-self-play-2 configs/fcbv-cpu.yaml configs/fcbv-cpu-self-play-2.yaml"
    "sim-sf-cpu-relabelled configs/sim-sf-cpu.yaml configs/sim-sf-cpu-relabelled.yaml"
  )
  fit_all "${models[@]}"
  $FCBV evaluate --config configs/eval/relabelled-cpu.yaml --evaluate.device "$DEVICE" --evaluate.model_device "$DEVICE" \
    "${EVAL[@]}" "${EVAL_ARGS[@]}"
fi

if has table; then
  $FCBV evaluate --config configs/eval/cpu.yaml --evaluate.device "$DEVICE" --evaluate.model_device "$DEVICE" "${EVAL[@]}" "${EVAL_ARGS[@]}"
fi
