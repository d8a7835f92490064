# configs/fcbv-cpu.yaml on the oracle's 1,300 transitions plus the 400 self-supervised ones of
# round 2 (configs/collect/cpu-self-supervised.yaml), the paper's iterative recipe at CPU scale:
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-self-supervised.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-self-supervised
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-self-supervised/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-self-supervised/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle, data/cpu/self_supervised]
