# FCBV-Net at CPU scale on eight times the oracle transitions (stack after configs/fcbv-cpu.yaml;
# configs/collect/cpu-oracle-x8.yaml): the same network, epochs and recipe, only more data.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-x8.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-x8
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-x8/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-x8/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle-x8]
