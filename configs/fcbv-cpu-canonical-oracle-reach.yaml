# The privileged upper bound of F_feat (configs/fcbv-cpu-canonical.yaml) on the transitions of the
# annotator with stand-ins for hidden landmarks (configs/collect/cpu-oracle-reach.yaml); stack after
# configs/fcbv-cpu.yaml and configs/fcbv-cpu-canonical.yaml:
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-canonical.yaml --config configs/fcbv-cpu-canonical-oracle-reach.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-canonical-oracle-reach
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-canonical-oracle-reach/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-canonical-oracle-reach/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle-reach]
