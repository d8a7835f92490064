# configs/sim-sf-cpu.yaml on the same transitions as configs/fcbv-cpu-self-supervised.yaml: the
# oracle's 1,300 and the 400 self-supervised ones of round 2.
#   fcbv fit --config configs/sim-sf-cpu.yaml --config configs/sim-sf-cpu-self-supervised.yaml
trainer:
  default_root_dir: runs/sim-sf-cpu-self-supervised
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/sim-sf-cpu-self-supervised/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/sim-sf-cpu-self-supervised/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle, data/cpu/self_supervised]
