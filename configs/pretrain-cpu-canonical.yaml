# F_feat pre-training at CPU scale with the canonical-coordinate term L_can beside L_CD and L_CO
# (docs/features.md, "Canonical coordinates"), on top of pretrain-cpu.yaml:
#   fcbv fit --config configs/pretrain-cpu.yaml --config configs/pretrain-cpu-canonical.yaml
# Everything else is pretrain-cpu.yaml's (the full-mix pool of 8-state chains).
trainer:
  default_root_dir: runs/pretrain-cpu-canonical
model:
  class_path: fcbv.models.features.FeaturePretrainer
  init_args:
    lambda_canonical: 1.0   # our choice (the paper has no such term): the weight of L_CD and L_CO
