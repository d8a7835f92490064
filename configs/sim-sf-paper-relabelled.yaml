# The paper-scale campaign's Sim-SF (scripts/paper_scale.sh, stage round3): configs/sim-sf.yaml
# (ResNeXt-50 + one U-Net decoder per head, 100 epochs, the paper's loss and optimiser) on the
# same transitions as configs/fcbv-paper-relabelled.yaml.
#   fcbv fit --config configs/sim-sf.yaml --config configs/sim-sf-paper-relabelled.yaml
trainer:
  default_root_dir: runs/sim-sf-paper-relabelled
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/sim-sf-paper-relabelled/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/sim-sf-paper-relabelled/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/paper/oracle, data/paper/self_supervised, data/paper/relabelled]
