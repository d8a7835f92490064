# configs/sim-sf-cpu.yaml on the same transitions as configs/fcbv-cpu-relabelled.yaml: the oracle's
# 1,300, round 2's 400 self-supervised ones and the oracle's re-labels of round 2's states.
#   fcbv fit --config configs/sim-sf-cpu.yaml --config configs/sim-sf-cpu-relabelled.yaml
trainer:
  default_root_dir: runs/sim-sf-cpu-relabelled
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/sim-sf-cpu-relabelled/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/sim-sf-cpu-relabelled/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle, data/cpu/self_supervised, data/cpu/relabelled]
