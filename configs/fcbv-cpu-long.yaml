# configs/fcbv-cpu.yaml trained for 14 epochs instead of 8 (stack after it): the CPU-scale model
# the zoo ships as fcbv-cpu; the 8-epoch run is the equal-budget row beside its ablations and Sim-SF.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-long.yaml
trainer:
  max_epochs: 14             # our choice
  default_root_dir: runs/fcbv-cpu-long
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-long/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-long/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
