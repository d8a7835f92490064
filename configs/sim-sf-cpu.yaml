# Sim-SF baseline at CPU scale (docs/results.md): `fcbv fit --config configs/sim-sf-cpu.yaml`.
# ResNeXt-50 (torchvision resnext50_32x4d, random init) + U-Net on the 192x192 RGB-D image,
# trained on the same 186 transitions as FCBV-Net's CPU-scale round 2 (examples/recipe_cpu.sh:
# the oracle, self-supervised and re-labelled folders). Loss weights, optimiser and batch are the
# paper's (as configs/fcbv-cpu.yaml); the slim shared decoder and the epochs are our CPU-scale
# choices (a ResNeXt-50 step of 8 images takes ~7-15 s on 2 shared cores).
seed_everything: 0
trainer:
  max_epochs: 8              # our choice: as configs/fcbv-cpu.yaml (on 2 CPU cores an epoch takes 20-30 min: a GPU job)
  accelerator: cpu
  reload_dataloaders_every_n_epochs: 1   # fresh augmentation draws every epoch
  log_every_n_steps: 5
  default_root_dir: runs/sim-sf-cpu
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/sim-sf-cpu/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/sim-sf-cpu/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.sim_sf.SimSF
  init_args:
    net:
      decoder_widths: [128, 64, 32, 32, 16]   # our choice: a slim U-Net for CPU (paper scale: 512 ... 32)
      separate_decoders: false                # our choice: one decoder shared by the four heads (paper scale: one each)
      head_mlp: [16]                          # our choice
      embedding_dim: 8       # paper: M_e = 8
      primitive_mlp: [128, 64]                # our choice, as configs/fcbv-cpu.yaml
      pair_mlp: [64, 64]                      # our choice, as configs/fcbv-cpu.yaml
      image_size: 192        # paper: 192x192
      table_depth: 2.0       # the camera height of the sim config (metres)
      depth_scale: 0.1       # our choice: 10 cm above the table -> 1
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
    roots: [data/cpu/oracle]   # the same transitions as configs/fcbv-cpu.yaml
    batch_size: 8            # paper
    val_fraction: 0.2        # paper: 80/20
    transitions: {heatmap_size: 192, heatmap_sigma: 4.0, num_points: 1024}   # the images are whole; points only subsampled as for FCBV-Net
