# configs/fcbv-cpu-done.yaml with seed 1 (stack after configs/fcbv-cpu.yaml): the same data and Done
# labels, other initial weights, batch order and augmentation draws, beside configs/fcbv-cpu-seed1.yaml.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-done-seed1.yaml
seed_everything: 1
model:
  init_args:
    done_coverage: 0.85
trainer:
  default_root_dir: runs/fcbv-cpu-done-s1
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-done-s1/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-done-s1/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
