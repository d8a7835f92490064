# F_feat reading colour beside xyz (docs/features.md, "Colour"), on top of pretrain-cpu.yaml:
#   fcbv fit --config configs/pretrain-cpu.yaml --config configs/pretrain-cpu-rgb.yaml
# The simulator's camera colours a garment by its outside and inside colours, a check print over
# its canonical (u, v) (CameraConfig.texture_period) and Lambert shading; everything else is
# pretrain-cpu.yaml's.
trainer:
  default_root_dir: runs/pretrain-cpu-rgb
model:
  class_path: fcbv.models.features.FeaturePretrainer
  init_args:
    use_rgb: true
    network:
      in_channels: 6   # xyz + rgb
