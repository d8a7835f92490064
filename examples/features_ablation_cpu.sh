#!/usr/bin/env bash
# One F_feat ablation at CPU scale (docs/features.md): two pre-trainings on the full-mix chain pool,
# side by side at one thread each, identical but for one overlay, each exported at its lowest
# validation loss and evaluated on identical seeded pairs of the unseen full-mix pool and of the
# unseen drag-only pool (which says what of the drag-only skill a model has).
#   curriculum: second stages from the shipped drag-only F_feat (runs/f_feat-cpu.pt, v6's):
#               plain configs/pretrain-cpu.yaml against + configs/pretrain-cpu-curriculum.yaml
#               (deformation levels and tolerant matching); the start is evaluated too
#   rgb:        from random weights: xyz only against + configs/pretrain-cpu-rgb.yaml (xyz + rgb)
#   canonical:  second stages from the shipped drag-only F_feat, as curriculum: plain against
#               + configs/pretrain-cpu-canonical.yaml (the canonical-coordinate term L_can)
# Every stage skips what is done, so a killed run, started again, continues. About an hour on a
# 2-core CPU (the pools ~20 min, once; the two fits ~30 min together; the evaluations ~10 min).
# On a GPU (DEVICE=cuda:0) the same runs take minutes: the pools are simulated there, the fits
# train there with WORKERS DataLoader workers each rendering pairs (default 4).
# Usage: [DEVICE=cuda:0] bash examples/features_ablation_cpu.sh {curriculum|rgb|canonical}   (outputs under runs/features-<ablation>/)
set -euo pipefail
ABLATION=${1:-}; FCBV=${FCBV:-fcbv}; ROOT=runs/features-$ABLATION; DEVICE=${DEVICE:-cpu}
case "$ABLATION" in
  curriculum) A=plain; B=curriculum; OVERLAY=configs/pretrain-cpu-curriculum.yaml; INIT=(--model.init_args.init_features runs/f_feat-cpu.pt) ;;
  canonical) A=plain; B=canonical; OVERLAY=configs/pretrain-cpu-canonical.yaml; INIT=(--model.init_args.init_features runs/f_feat-cpu.pt) ;;
  rgb) A=xyz; B=rgb; OVERLAY=configs/pretrain-cpu-rgb.yaml; INIT=() ;;
  *) echo "usage: $0 {curriculum|rgb|canonical}" >&2; exit 2 ;;
esac
if [ "$DEVICE" = cpu ]; then
  export OMP_NUM_THREADS=1   # two processes, one core each
  POOL=(); TRAIN=(); EVAL=()
else
  POOL=(--pools.device "$DEVICE"); EVAL=(--features.device "$DEVICE")
  TRAIN=(--trainer.accelerator gpu --trainer.devices 1 --data.init_args.num_workers "${WORKERS:-4}")
fi
mkdir -p $ROOT
[ -f runs/f_feat-cpu.pt ] || $FCBV features export --ckpt checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt --out runs/f_feat-cpu.pt
pool() { $FCBV data pools --config "configs/data/$1.yaml" "${POOL[@]}" > "$ROOT/$1.log" 2>&1; }   # resumes; a built pool returns at once
pool pools-cpu-train & p1=$!
{ pool pools-cpu-unseen; pool pools-cpu-drag-unseen; } & p2=$!
wait $p1 $p2
fit() {  # NAME [CONFIG...]: one pre-training; a killed fit resumes from its last.ckpt
  local name=$1; shift; local run=$ROOT/$name configs=() resume=()
  [ -f $run/done ] && return 0
  for c in "$@"; do configs+=(--config "$c"); done
  mkdir -p $run; local last; last=$(find $run -name last.ckpt | head -1)
  [ -n "$last" ] && resume=(--ckpt_path "$last")
  $FCBV fit --config configs/pretrain-cpu.yaml "${configs[@]}" "${INIT[@]}" "${TRAIN[@]}" \
    --trainer.default_root_dir $run --trainer.enable_progress_bar false "${resume[@]}" > $ROOT/$name.log 2>&1
  touch $run/done
}
fit $A & p1=$!
fit $B $OVERLAY & p2=$!
wait $p1 $p2
for name in $A $B; do
  ckpt=$(find $ROOT/$name -name best.ckpt | head -1)
  [ -f $ROOT/$name/f_feat.pt ] || $FCBV features export --ckpt "$ckpt" --out $ROOT/$name/f_feat.pt
done
evaluate() {  # NAME POOL FEATURES: the correspondence table of one F_feat on one unseen pool
  [ -f $ROOT/$1/eval-$2/table.md ] || $FCBV features eval --features.features $3 \
    --features.pool data/pools-cpu-$2/unseen --features.out $ROOT/$1/eval-$2 \
    --features.sim.garments.edge_length 0.025 --features.sim.camera.num_points 1024 "${EVAL[@]}" > $ROOT/$1-eval-$2.log 2>&1
}
names=($A $B)
{ evaluate $A chain $ROOT/$A/f_feat.pt; evaluate $A drag $ROOT/$A/f_feat.pt; [ "${INIT[*]}" ] && evaluate start chain runs/f_feat-cpu.pt || true; } & p1=$!
{ evaluate $B chain $ROOT/$B/f_feat.pt; evaluate $B drag $ROOT/$B/f_feat.pt; [ "${INIT[*]}" ] && evaluate start drag runs/f_feat-cpu.pt || true; } & p2=$!
wait $p1 $p2
[ "${INIT[*]}" ] && names=(start "${names[@]}")
for name in "${names[@]}"; do for p in chain drag; do echo "== $name on $p"; cat $ROOT/$name/eval-$p/table.md; done; done
