# Tiny settings for tests/test_paper_scale_script.py, stacked after configs/fcbv.yaml by
# scripts/paper_scale.sh (OVERLAY=tests/paper_scale_tiny): a two-level decoder on the test's
# 16-channel F_feat (runs/f_feat.pt, put there by the test), 3 epochs on the CPU.
trainer:
  max_epochs: 3
  accelerator: cpu
  enable_progress_bar: false
  enable_model_summary: false
model:
  class_path: fcbv.models.fcbv_net.FCBVNet
  init_args:
    features: runs/f_feat.pt
    net:
      decoder:
        in_channels: 19      # 3 + D (D = 16)
        set_abstractions:
          - {samples: 32, radius: 0.3, neighbours: 8, mlp: [16]}
          - {samples: 8, radius: 0.6, neighbours: 8, mlp: [32]}
        global_mlp: null
        propagations:
          - {k: 3, mlp: [32]}
          - {k: 3, mlp: [16]}
        head: [16]
      head_mlp: [16]
      primitive_mlp: [16]
      pair_mlp: [16]
      image_size: 192
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    batch_size: 2
    num_workers: 0
