# Stage 1 of the CPU-scale F_feat curriculum (docs/features.md), on top of pretrain-cpu.yaml:
#   fcbv data pools --config configs/data/pools-cpu-drag-train.yaml
#   fcbv fit --config configs/pretrain-cpu.yaml --config configs/pretrain-cpu-drag.yaml
# Pairs come from the drag-only pool; everything else is pretrain-cpu.yaml's.
trainer:
  default_root_dir: runs/pretrain-cpu-drag
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/pools-cpu-drag/train]
