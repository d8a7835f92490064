# configs/fcbv-cpu.yaml with Done learned from coverage (stack after it): every annotated label of a
# state already at or above 0.85 coverage is Done for the class loss and W_class, its action still
# trains the Q maps and NN_Q (FCBVNet done_coverage, fcbv.data.labels.class_targets; our choice, an
# ablation switch). The oracle acts on to 0.92 with late PickPlaces that a learned policy does not
# place as well; 0.85 sits above the 0.80 of Steps80 by the margin of a classifier that is unsure
# near its boundary.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-done.yaml
model:
  init_args:
    done_coverage: 0.85
trainer:
  default_root_dir: runs/fcbv-cpu-done
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-done/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-done/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
