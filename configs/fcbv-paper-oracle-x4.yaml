# The paper-scale campaign's second row (scripts/paper_scale.sh, stage x4): configs/fcbv.yaml on
# four times the oracle's transitions (5,200, configs/collect/paper-oracle-x4.yaml), nothing else changed.
#   fcbv fit --config configs/fcbv.yaml --config configs/fcbv-paper-oracle-x4.yaml
trainer:
  default_root_dir: runs/fcbv-paper-oracle-x4
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-paper-oracle-x4/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-paper-oracle-x4/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/paper/oracle-x4]
