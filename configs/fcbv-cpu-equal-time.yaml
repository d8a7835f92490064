# configs/fcbv-cpu.yaml trained for 48 epochs (stack after it): about the wall time of Sim-SF's 15
# CPU-scale epochs on a 2-core CPU (FCBV-Net 1.4 min an epoch, Sim-SF about 4.5), so the two
# compare at equal compute instead of equal epochs. Resumable from the 14-epoch model:
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-equal-time.yaml [--ckpt_path CKPT]
trainer:
  max_epochs: 48             # our choice: equal wall time with Sim-SF's 15 epochs
  default_root_dir: runs/fcbv-cpu-equal-time
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-equal-time/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-equal-time/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
