#!/usr/bin/env bash
# F_feat on one GPU (docs/features.md): self-play deformation pools, LCD/LCO pre-training with the
# state-gap curriculum for a fixed wall time, export, and the correspondence evaluation.
# Usage: [MIX=chain|drag] bash examples/features_gpu.sh {cpu|paper} MAX_TIME [POOL_ARGS...]
#   cpu:   the CPU-scale model (configs/pretrain-cpu.yaml, D = 64, 1,024 points) trained on the GPU
#   paper: the paper-scale model (configs/pretrain.yaml, D = 512, 10,000 points)
#   MIX:   chain (default): pools of every random primitive; drag: the drag-only pools and their
#          stage config (configs/pretrain-drag.yaml, pretrain-cpu-drag.yaml)
#   MAX_TIME: Lightning's DD:HH:MM:SS; POOL_ARGS go to both `fcbv data pools` calls (e.g. a
#   smaller pool: --pools.garments 128 --pools.states 16); pools already built are reused.
#   FIT_ARGS (env) go to `fcbv fit`.
set -euo pipefail
SCALE=$1; MAX_TIME=$2; shift 2
FCBV=${FCBV:-fcbv}; MIX=${MIX:-chain}
case "$SCALE/$MIX" in
  cpu/chain) POOLS=data/pools-cpu-chain; POOL_CONFIG=configs/data/pools-cpu; STAGE=() ;;
  cpu/drag) POOLS=data/pools-cpu-drag; POOL_CONFIG=configs/data/pools-cpu-drag; STAGE=(--config configs/pretrain-cpu-drag.yaml) ;;
  paper/chain) POOLS=data/pools; POOL_CONFIG=configs/data/pools; STAGE=() ;;
  paper/drag) POOLS=data/pools-drag; POOL_CONFIG=configs/data/pools-drag; STAGE=(--config configs/pretrain-drag.yaml) ;;
  *) echo "usage: [MIX=chain|drag] $0 {cpu|paper} MAX_TIME [POOL_ARGS...]" >&2; exit 2 ;;
esac
if [ "$SCALE" = cpu ]; then
  CONFIG=configs/pretrain-cpu.yaml; RUN=runs/pretrain-cpu
  EVAL=(--features.sim.garments.edge_length 0.025 --features.sim.camera.num_points 1024)
else
  CONFIG=configs/pretrain.yaml; RUN=runs/pretrain; EVAL=()
fi
[ "$MIX" = chain ] || RUN=$RUN-$MIX
OUT=runs/f_feat-$SCALE-$MIX.pt
[ -f "$POOLS/train/pool.json" ] || $FCBV data pools --config "$POOL_CONFIG-train.yaml" --pools.device cuda:0 "$@"
[ -f "$POOLS/unseen/pool.json" ] || $FCBV data pools --config "$POOL_CONFIG-unseen.yaml" --pools.device cuda:0 "$@"
$FCBV fit --config "$CONFIG" "${STAGE[@]}" --trainer.accelerator gpu --trainer.devices 1 --trainer.max_time "$MAX_TIME" \
  --trainer.enable_progress_bar false ${FIT_ARGS:-}
CKPT=$(ls -t $(find "$RUN" -name best.ckpt) | head -1)  # the lowest validation loss
$FCBV features export --ckpt "$CKPT" --out "$OUT"
$FCBV features eval --features.features "$OUT" --features.pool "$POOLS/unseen" --features.device cuda:0 \
  --features.out "$RUN/eval" "${EVAL[@]}"
