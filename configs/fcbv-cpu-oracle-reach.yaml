# FCBV-Net at CPU scale on the transitions of the annotator with stand-ins for hidden landmarks
# (stack after configs/fcbv-cpu.yaml; configs/collect/cpu-oracle-reach.yaml): the same network,
# epochs and recipe as on data/cpu/oracle, only the annotator's fling fallback changed.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-oracle-reach.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-oracle-reach
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-oracle-reach/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-oracle-reach/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle-reach]
