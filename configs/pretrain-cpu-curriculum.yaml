# F_feat pre-training at CPU scale with a deformation-level curriculum and tolerant matching
# (docs/features.md, "Curriculum and tolerant matching"), on top of pretrain-cpu.yaml:
#   fcbv fit --config configs/pretrain-cpu.yaml --config configs/pretrain-cpu-curriculum.yaml
# Everything else is pretrain-cpu.yaml's (the full-mix pool of 8-state chains).
trainer:
  default_root_dir: runs/pretrain-cpu-curriculum
model:
  class_path: fcbv.models.features.FeaturePretrainer
  init_args:
    match_tolerance: 0.1   # our choice, as configs/pretrain-curriculum.yaml: the negative exclusion radius
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    # our choice: states 0..2 first, all 8 states by epoch 8, as state_gap's schedule
    deformation_level: [2, 7]
    deformation_level_epochs: 8
