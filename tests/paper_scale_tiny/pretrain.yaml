# Tiny settings for tests/test_paper_scale_script.py, stacked after configs/pretrain.yaml: a
# two-level PointNet++ with D = 16 (as tests/fakes.py tiny_network), 2 epochs of 4 pairs on the CPU.
trainer:
  max_epochs: 2
  accelerator: cpu
  enable_progress_bar: false
  enable_model_summary: false
model:
  class_path: fcbv.models.features.FeaturePretrainer
  init_args:
    network:
      in_channels: 3
      set_abstractions:
        - {samples: 32, radius: 0.3, neighbours: 8, mlp: [16, 16]}
        - {samples: 8, radius: 0.6, neighbours: 8, mlp: [16, 32]}
      global_mlp: [32, 32]
      propagations:
        - {k: 1, mlp: [32]}
        - {k: 3, mlp: [32]}
        - {k: 3, mlp: [16]}
      head: [16, 16]
    anchors: 16
    negatives: 8
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    state_gap: [1, 1]
    state_gap_epochs: 1
    pairs_per_epoch: 4
    batch_size: 2
    num_workers: 0
    sim:
      garments: {edge_length: 0.05}
      camera: {num_points: 300}
