# configs/fcbv-cpu.yaml with another seed (stack after it): the same data and budget, other
# initial weights, batch order and augmentation draws, so the spread of one training run is
# measured beside the ablations.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-seed2.yaml
seed_everything: 2
trainer:
  default_root_dir: runs/fcbv-cpu-s2
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-s2/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-s2/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
