# configs/fcbv-cpu-x4.yaml with another seed (stack after configs/fcbv-cpu.yaml and it): the same
# 5,200 transitions and budget, other initial weights, batch order and augmentation draws, so the
# spread of one training run is measured beside the gain of more data.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-x4.yaml --config configs/fcbv-cpu-x4-seed1.yaml
seed_everything: 1
trainer:
  default_root_dir: runs/fcbv-cpu-x4-s1
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-x4-s1/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-x4-s1/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
