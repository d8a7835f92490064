# Sim-SF at CPU scale on the transitions of configs/fcbv-cpu-x4.yaml: four times the oracle's
# 1,300 (stack after configs/sim-sf-cpu.yaml; configs/collect/cpu-oracle-x4.yaml), so FCBV-Net on
# 5,200 meets Sim-SF on the same transitions (examples/data_scale.sh with X8=1).
#   fcbv fit --config configs/sim-sf-cpu.yaml --config configs/sim-sf-cpu-x4.yaml
trainer:
  default_root_dir: runs/sim-sf-cpu-x4
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/sim-sf-cpu-x4/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/sim-sf-cpu-x4/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle-x4]
