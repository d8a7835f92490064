# Sim-SF baseline at paper scale (100 epochs, batch 8, the paper's optimiser) on one GPU:
#   fcbv fit --config configs/sim-sf.yaml
# several GPUs: --trainer.devices 4 --trainer.strategy ddp.
# ResNeXt-50 encoder (torchvision resnext50_32x4d, random init: no weights are downloaded) with
# one U-Net decoder per head on the 192x192 RGB-D image; features learned with the policy.
# Data: the same three folders as configs/fcbv.yaml. Decoder widths are our choice
# (fcbv.models.sim_sf.SimSFConfig); every loss and optimiser number is the paper's.
seed_everything: 0
trainer:
  max_epochs: 100            # paper
  accelerator: gpu
  devices: 1
  reload_dataloaders_every_n_epochs: 1   # fresh augmentation draws every epoch
  log_every_n_steps: 10
  default_root_dir: runs/sim-sf
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.sim_sf.SimSF
  init_args:
    net:
      decoder_widths: [512, 256, 128, 64, 32]  # our choice: bottleneck (1/32) up to 192x192
      separate_decoders: true  # paper: "U-Net decoders", one per head
      head_mlp: [32]           # our choice
      embedding_dim: 8         # paper: M_e = 8
      primitive_mlp: [512, 256]  # our choice, as FCBV-Net's
      pair_mlp: [64, 64]       # our choice, as FCBV-Net's
      image_size: 192          # paper: 192x192
      table_depth: 2.0         # the camera height of the sim config (metres)
      depth_scale: 0.1         # our choice: 10 cm above the table -> 1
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
    roots: [data/oracle, data/recipe/self_supervised, data/recipe/relabelled]
    batch_size: 8            # paper
    val_fraction: 0.2        # paper: 80/20
    num_workers: 8
    transitions: {heatmap_size: 192, heatmap_sigma: 4.0}
