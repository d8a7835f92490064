# FCBV-Net at CPU scale (docs/training.md): `fcbv fit --config configs/fcbv-cpu.yaml`.
# Needs the CPU-scale F_feat (configs/pretrain-cpu.yaml, then `fcbv features export`) and the
# CPU-scale recipe data (configs/collect/cpu-*.yaml). Loss weights, optimiser and batch are the
# paper's; network widths, points and epochs are our CPU-scale choices.
seed_everything: 0
trainer:
  max_epochs: 8              # our choice: the equal budget of the CPU-scale table (FCBV-Net, its ablations, Sim-SF); configs/fcbv-cpu-long.yaml trains 14
  accelerator: cpu
  reload_dataloaders_every_n_epochs: 1   # fresh augmentation draws every epoch
  log_every_n_steps: 5
  default_root_dir: runs/fcbv-cpu
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.fcbv_net.FCBVNet
  init_args:
    features: runs/f_feat-cpu.pt
    net:
      decoder:
        in_channels: 67      # 3 + D (D = 64 at CPU scale)
        set_abstractions:
          - {samples: 512, radius: 0.05, neighbours: 16, mlp: [64, 64, 128]}
          - {samples: 128, radius: 0.12, neighbours: 16, mlp: [128, 128, 256]}
          - {samples: 32, radius: 0.25, neighbours: 16, mlp: [256, 256]}
        global_mlp: null
        propagations:
          - {k: 3, mlp: [256]}
          - {k: 3, mlp: [128]}
          - {k: 3, mlp: [128, 64]}
        head: [64]
      head_mlp: [64, 32]
      embedding_dim: 8       # paper: M_e = 8
      primitive_mlp: [128, 64]
      pair_mlp: [64, 64]
      image_size: 192        # paper: 192x192
    lambda_heatmap: [2500.0, 2500.0, 2500.0, 2500.0]   # our choice (the paper names no lambda_h): as lambda_v
    lambda_value: 2500.0     # paper
    lambda_class: 80.0       # paper
    class_weights: balanced  # our reading of the paper's W_class: inverse label frequency of the training split
    dynamic_weight: prediction   # paper: W_dyn from the projected predicted map (detached)
    heatmap_average: cell_max    # our choice (paper: the whole plane): each garment pixel vs its cell's largest target, so off-garment places count
    lr: 0.0004               # paper
    weight_decay: 0.000001   # paper
    lr_gamma: 0.97           # paper
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle]
    batch_size: 8            # paper
    val_fraction: 0.2        # paper: 80/20
    transitions: {heatmap_size: 192, heatmap_sigma: 4.0, num_points: 1024}   # CPU scale: F_feat-cpu saw 1,024-point clouds
