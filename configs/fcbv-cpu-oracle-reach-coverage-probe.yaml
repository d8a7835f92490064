# The coverage head fitted onto FCBV-Net trained on the annotator's transitions with stand-ins for
# hidden landmarks (layered on configs/fcbv-cpu.yaml + configs/fcbv-cpu-coverage-probe.yaml): the
# same head, epochs and data as the probe on v6, only the frozen network it is fitted onto changed.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-coverage-probe.yaml \
#            --config configs/fcbv-cpu-oracle-reach-coverage-probe.yaml
# Needs runs/fcbv-cpu-oracle-reach/checkpoints/last.ckpt (configs/fcbv-cpu-oracle-reach.yaml).
trainer:
  default_root_dir: runs/fcbv-cpu-oracle-reach-coverage-probe
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-oracle-reach-coverage-probe/checkpoints, monitor: val/coverage_mae, mode: min, filename: best, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-oracle-reach-coverage-probe/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  init_args:
    init_weights: runs/fcbv-cpu-oracle-reach/checkpoints/last.ckpt
