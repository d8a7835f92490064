# Round 1 of the paper-scale campaign (scripts/paper_scale.sh, stage fit): FCBV-Net at paper
# scale (configs/fcbv.yaml: N = 10,000, D = 512, 100 epochs, the paper's loss and optimiser) on the
# oracle's 1,300 transitions (configs/collect/paper-oracle.yaml). It collects the self-supervised round.
#   fcbv fit --config configs/fcbv.yaml --config configs/fcbv-paper-oracle.yaml
trainer:
  default_root_dir: runs/fcbv-paper-oracle
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-paper-oracle/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-paper-oracle/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/paper/oracle]
