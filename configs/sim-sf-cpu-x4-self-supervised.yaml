# Sim-SF at CPU scale on the transitions of configs/fcbv-cpu-x4-self-supervised.yaml: four times the oracle's,
# and a self-supervised round of 1,600 by the zoo's fcbv-cpu v6
# (stack after configs/sim-sf-cpu.yaml; configs/collect/cpu-{oracle-x4,self-supervised-v6}.yaml).
#   fcbv fit --config configs/sim-sf-cpu.yaml --config configs/sim-sf-cpu-x4-self-supervised.yaml
trainer:
  default_root_dir: runs/sim-sf-cpu-x4-self-supervised
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/sim-sf-cpu-x4-self-supervised/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/sim-sf-cpu-x4-self-supervised/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle-x4, data/cpu/self_supervised-v6]
