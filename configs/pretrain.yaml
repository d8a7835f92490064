# F_feat pre-training at paper scale (N = 10,000 points, D = 512), on one GPU:
#   fcbv data pools --config configs/data/pools-train.yaml --pools.device cuda:0
#   fcbv fit --config configs/pretrain.yaml
# The paper gives no pre-training numbers beyond D; the optimiser, pair counts and network
# widths are our choices (network: configs default = fcbv.models.pointnet2.PointNet2Config).
seed_everything: 0
trainer:
  max_epochs: 40
  accelerator: gpu
  devices: 1
  reload_dataloaders_every_n_epochs: 1   # the datasets draw fresh pairs per epoch
  log_every_n_steps: 20
  default_root_dir: runs/pretrain
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.features.FeaturePretrainer
  init_args:
    use_rgb: false         # geometry only (the paper's F_feat reads the cloud)
    temperature: 0.1       # our choice (UniGarmentManip); the paper gives none
    negatives: 150         # our choice (UniGarmentManip)
    anchors: 512
    match_max_distance: 0.03
    negative_min_distance: 0.1
    lr: 0.001
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    mode: deformations
    roots: [data/pools/train]
    state_gap: [1, 30]        # our choice: pairs one action apart first, any two of the 31 states by epoch 20
    state_gap_epochs: 20
    pairs_per_epoch: 2048
    cross_garment_probability: 0.5
    batch_size: 8
    num_workers: 8
    # sizes vary (our choice); turns are left out: from raw xyz a PointNet++ learns turn-invariance only
    # slowly (docs/features.md), and a mirror would swap left and right labels
    augment: {rotation: [0.0, 0.0], scale: [0.9, 1.1], flip_probability: 0.0}
    sim:
      camera: {num_points: 10000}      # paper: N = 10,000
