# Stage 2 of the CPU-scale F_feat curriculum (docs/features.md): from stage 1's export, a lower
# learning rate and every point of the other cloud as negatives. On top of the stage-1 configs:
#   fcbv fit --config configs/pretrain-cpu.yaml --config configs/pretrain-cpu-drag.yaml \
#       --config configs/pretrain-cpu-drag-2.yaml
trainer:
  default_root_dir: runs/pretrain-cpu-drag-2
model:
  class_path: fcbv.models.features.FeaturePretrainer
  init_args:
    init_features: runs/f_feat-cpu-drag.pt   # stage 1, exported with `fcbv features export`
    lr: 0.0003             # our choice: stage 1's 1e-3 / 3 for the second pass
    negatives: null        # our choice: every point of the other cloud (the evaluation's task)
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    state_gap: [7, 7]      # stage 1 already covered near pairs: any two of the 8 states from the start
