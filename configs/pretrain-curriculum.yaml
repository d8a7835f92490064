# F_feat pre-training at paper scale with a deformation-level curriculum and tolerant matching
# (docs/features.md, "Curriculum and tolerant matching"), on top of pretrain.yaml:
#   fcbv fit --config configs/pretrain.yaml --config configs/pretrain-curriculum.yaml
# Everything else is pretrain.yaml's (the full-mix pool of 31-state chains).
trainer:
  default_root_dir: runs/pretrain-curriculum
model:
  class_path: fcbv.models.features.FeaturePretrainer
  init_args:
    # our choice: 0.1 canonical, the negative exclusion radius (a stand-in any farther would be a
    # valid negative of an exact match); UniGarmentManip's cap of ~100 flat-state neighbours is
    # 0.12-0.16 canonical on our 2 cm meshes, of which the nearest visible one is what is taken
    match_tolerance: 0.1
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    # our choice: states 0..2 (flat and up to two random actions) first, all 31 states by
    # epoch 20, as state_gap's schedule: the last half of the 40 epochs sees the full mix
    deformation_level: [2, 30]
    deformation_level_epochs: 20
