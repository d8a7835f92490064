# F_feat pre-training at CPU scale (LCD + LCO), `fcbv fit --config configs/pretrain-cpu.yaml`.
# Pools first: `fcbv data pools --config configs/data/pools-cpu-train.yaml` (and -unseen for
# `fcbv features eval`). Every size below is our CPU-scale choice; configs/pretrain.yaml is the
# paper-scale run (N = 10,000, D = 512).
seed_everything: 0
trainer:
  max_epochs: 40
  accelerator: cpu
  reload_dataloaders_every_n_epochs: 1   # the datasets draw fresh pairs per epoch
  log_every_n_steps: 8
  default_root_dir: runs/pretrain-cpu
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.features.FeaturePretrainer
  init_args:
    network:
      in_channels: 3
      set_abstractions:
        - {samples: 512, radius: 0.05, neighbours: 16, mlp: [32, 32, 64]}
        - {samples: 128, radius: 0.12, neighbours: 16, mlp: [64, 64, 128]}
      global_mlp: [128, 256]
      propagations:
        - {k: 1, mlp: [128]}
        - {k: 3, mlp: [128]}
        - {k: 3, mlp: [64]}
      head: [64, 64]       # D = 64 at CPU scale (paper: 512)
    temperature: 0.1       # our choice (UniGarmentManip); the paper gives none
    negatives: 150         # our choice (UniGarmentManip)
    anchors: 256
    match_max_distance: 0.03
    negative_min_distance: 0.1
    lr: 0.001
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    mode: deformations
    roots: [data/pools-cpu-chain/train]
    state_gap: [1, 7]         # our choice: pairs one action apart first, any two of the 8 states by epoch 8
    state_gap_epochs: 8
    pairs_per_epoch: 256
    cross_garment_probability: 0.5
    batch_size: 8
    # sizes vary (our choice); turns are left out: from raw xyz a PointNet++ learns turn-invariance only
    # slowly (docs/features.md), and a mirror would swap left and right labels
    augment: {rotation: [0.0, 0.0], scale: [0.9, 1.1], flip_probability: 0.0}
    sim:
      garments: {edge_length: 0.025}   # the pools' resolution
      camera: {num_points: 1024}       # CPU scale (paper: 10,000)
