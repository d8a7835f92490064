#!/usr/bin/env bash
# Done from coverage at CPU scale (docs/results.md, "Done from coverage"): the oracle's 1,300
# transitions (configs/collect/cpu-oracle.yaml, two workers), FCBV-Net on them with and without
# done_coverage 0.85 (configs/fcbv-cpu.yaml, + configs/fcbv-cpu-done.yaml), seeds 0 and 1 each
# (+ configs/fcbv-cpu-seed1.yaml, configs/fcbv-cpu-done-seed1.yaml), two fits at a time at one
# thread each, then configs/eval/done-cpu.yaml on the CPU table's 20 unseen starts. Every stage
# skips what is done, so a killed run, started again, continues (a fit from its last.ckpt, the
# evaluation from the methods it kept). A few hours on a 2-core CPU.
# Usage: bash examples/done_cpu.sh      (outputs under runs/, the table in runs/eval-done-cpu/)
set -euo pipefail
FCBV=${FCBV:-fcbv}
export OMP_NUM_THREADS=1   # two processes, one core each
mkdir -p runs
[ -f runs/f_feat-cpu.pt ] || $FCBV features export --ckpt checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt --out runs/f_feat-cpu.pt
$FCBV collect --config configs/collect/cpu-oracle.yaml > runs/done-collect.log 2>&1   # resumes; a full folder returns at once
fit() {  # NAME OVERLAY...: one fit on configs/fcbv-cpu.yaml (each overlay names its run folder runs/NAME)
  local name=$1; shift; local configs=(--config configs/fcbv-cpu.yaml) resume=()
  [ -f runs/$name/done ] && return 0
  for c in "$@"; do configs+=(--config "$c"); done
  [ -f runs/$name/checkpoints/last.ckpt ] && resume=(--ckpt_path runs/$name/checkpoints/last.ckpt)
  $FCBV fit "${configs[@]}" --trainer.enable_progress_bar false "${resume[@]}" > runs/$name.log 2>&1
  touch runs/$name/done
}
fit fcbv-cpu & p1=$!
fit fcbv-cpu-done configs/fcbv-cpu-done.yaml & p2=$!
wait $p1 $p2
fit fcbv-cpu-s1 configs/fcbv-cpu-seed1.yaml & p1=$!
fit fcbv-cpu-done-s1 configs/fcbv-cpu-done-seed1.yaml & p2=$!
wait $p1 $p2
$FCBV evaluate --config configs/eval/done-cpu.yaml
