# configs/fcbv-cpu-relabelled.yaml plus a second self-supervised round collected by the round-2
# model (configs/collect/cpu-self-supervised-2.yaml). Our addition to the paper's three rounds:
# the recipe repeated once with a better collector.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-self-play-2.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-self-play-2
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-self-play-2/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-self-play-2/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle, data/cpu/self_supervised, data/cpu/relabelled, data/cpu/self_supervised_2]
