# The paper-scale campaign's FCBV-Net (scripts/paper_scale.sh, stage round3): configs/fcbv.yaml on
# the paper's recipe, the oracle's 1,300, the round-1 model's ~1,100 self-supervised transitions
# and the oracle's re-labels of 64 % of their states (~700).
#   fcbv fit --config configs/fcbv.yaml --config configs/fcbv-paper-relabelled.yaml
trainer:
  default_root_dir: runs/fcbv-paper-relabelled
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-paper-relabelled/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-paper-relabelled/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/paper/oracle, data/paper/self_supervised, data/paper/relabelled]
