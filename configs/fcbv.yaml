# FCBV-Net at paper scale (N = 10,000, D = 512, 100 epochs, batch 8) on one GPU:
#   fcbv fit --config configs/fcbv.yaml
# several GPUs: --trainer.devices 4 --trainer.strategy ddp (configs/fcbv-ddp.yaml).
# Data: the iterative recipe's three folders (configs/collect/oracle.yaml,
# recipe-self-supervised.yaml, recipe-relabel.yaml). Network widths are our choice
# (fcbv.models.fcbv_net.value_decoder_network); every loss and optimiser number is the paper's.
seed_everything: 0
trainer:
  max_epochs: 100            # paper
  accelerator: gpu
  devices: 1
  reload_dataloaders_every_n_epochs: 1   # fresh augmentation draws every epoch
  log_every_n_steps: 10
  default_root_dir: runs/fcbv
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.fcbv_net.FCBVNet
  init_args:
    features: runs/f_feat.pt  # D = 512 (configs/pretrain.yaml, then fcbv features export)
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
