# Stage 1 of the paper-scale F_feat curriculum (docs/features.md), on top of pretrain.yaml:
#   fcbv data pools --config configs/data/pools-drag-train.yaml --pools.device cuda:0
#   fcbv fit --config configs/pretrain.yaml --config configs/pretrain-drag.yaml
# Pairs come from the drag-only pool; everything else is pretrain.yaml's.
trainer:
  default_root_dir: runs/pretrain-drag
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/pools-drag/train]
