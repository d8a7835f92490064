#!/usr/bin/env bash
# Does the deformation-level curriculum with tolerant matching (configs/pretrain-cpu-curriculum.yaml)
# carry F_feat from drags to the full mix of primitives (docs/features.md, "Curriculum and tolerant
# matching")? Two CPU-scale second stages from the shipped drag-only F_feat on the full-mix chain
# pool, side by side at one thread each, identical but for the overlay:
#   plain:      configs/pretrain-cpu.yaml from runs/f_feat-cpu.pt
#   curriculum: the same + configs/pretrain-cpu-curriculum.yaml
# each exported at its lowest validation loss and evaluated (identical seeded pairs) on the unseen
# full-mix pool and on the unseen drag-only pool (what of the drag-only skill is kept), beside the
# shipped F_feat they start from ("start").
# Every stage skips what is done, so a killed run, started again, continues. About an hour on a
# 2-core CPU (pools ~30 min, the two fits ~30 min together).
# Usage: bash examples/features_curriculum_cpu.sh   (outputs under runs/features-curriculum/)
set -euo pipefail
FCBV=${FCBV:-fcbv}; ROOT=runs/features-curriculum
export OMP_NUM_THREADS=1   # two processes, one core each
mkdir -p $ROOT
[ -f runs/f_feat-cpu.pt ] || $FCBV features export --ckpt checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt --out runs/f_feat-cpu.pt
pool() { $FCBV data pools --config "configs/data/$1.yaml" > "$ROOT/$1.log" 2>&1; }   # resumes; a built pool returns at once
pool pools-cpu-train & p1=$!
{ pool pools-cpu-unseen; pool pools-cpu-drag-unseen; } & p2=$!
wait $p1 $p2
fit() {  # NAME [CONFIG...]: a second stage from runs/f_feat-cpu.pt; a killed fit resumes from last.ckpt
  local name=$1; shift; local run=$ROOT/$name configs=() resume=()
  [ -f $run/done ] && return 0
  for c in "$@"; do configs+=(--config "$c"); done
  mkdir -p $run; local last; last=$(find $run -name last.ckpt | head -1)
  [ -n "$last" ] && resume=(--ckpt_path "$last")
  $FCBV fit --config configs/pretrain-cpu.yaml "${configs[@]}" --model.init_args.init_features runs/f_feat-cpu.pt \
    --trainer.default_root_dir $run --trainer.enable_progress_bar false "${resume[@]}" > $ROOT/$name.log 2>&1
  touch $run/done
}
fit plain & p1=$!
fit curriculum configs/pretrain-cpu-curriculum.yaml & p2=$!
wait $p1 $p2
for name in plain curriculum; do
  ckpt=$(find $ROOT/$name -name best.ckpt | head -1)
  [ -f $ROOT/$name/f_feat.pt ] || $FCBV features export --ckpt "$ckpt" --out $ROOT/$name/f_feat.pt
done
evaluate() {  # NAME POOL FEATURES: the correspondence table of one F_feat on one unseen pool
  [ -f $ROOT/$1/eval-$2/table.md ] || $FCBV features eval --features.features $3 \
    --features.pool data/pools-cpu-$2/unseen --features.out $ROOT/$1/eval-$2 \
    --features.sim.garments.edge_length 0.025 --features.sim.camera.num_points 1024 > $ROOT/$1-eval-$2.log 2>&1
}
# the two second stages, and the shipped drag-only F_feat they start from
{ evaluate plain chain $ROOT/plain/f_feat.pt; evaluate plain drag $ROOT/plain/f_feat.pt; evaluate start chain runs/f_feat-cpu.pt; } & p1=$!
{ evaluate curriculum chain $ROOT/curriculum/f_feat.pt; evaluate curriculum drag $ROOT/curriculum/f_feat.pt; evaluate start drag runs/f_feat-cpu.pt; } & p2=$!
wait $p1 $p2
for name in start plain curriculum; do for p in chain drag; do echo "== $name on $p"; cat $ROOT/$name/eval-$p/table.md; done; done
