# configs/fcbv-cpu-f-feat-xyz.yaml trained on to 14 epochs, as configs/fcbv-cpu-long.yaml does
# for the paper's X_in (stack after both; resume from the 8-epoch checkpoint):
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-f-feat-xyz.yaml \
#     --config configs/fcbv-cpu-f-feat-xyz-long.yaml --ckpt_path runs/fcbv-cpu-f-feat-xyz/last.ckpt
trainer:
  max_epochs: 14             # our choice, as configs/fcbv-cpu-long.yaml
  default_root_dir: runs/fcbv-cpu-f-feat-xyz-long
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-f-feat-xyz-long/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-f-feat-xyz-long/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
