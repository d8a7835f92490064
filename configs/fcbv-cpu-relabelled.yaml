# configs/fcbv-cpu.yaml on the transitions of configs/fcbv-cpu-self-supervised.yaml plus the
# oracle's re-labels of a share of round 2's states (configs/collect/cpu-relabel.yaml), the
# paper's round 3 at CPU scale: the primitive head sees the oracle's choices in the states the
# model itself reaches.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-relabelled.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-relabelled
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-relabelled/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-relabelled/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle, data/cpu/self_supervised, data/cpu/relabelled]
