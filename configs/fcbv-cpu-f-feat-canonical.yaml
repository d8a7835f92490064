# FCBV-Net at CPU scale with another frozen F_feat (stack after configs/fcbv-cpu.yaml): the shipped
# drag-only F_feat pre-trained further on the full-mix pool with the canonical-coordinate term (examples/features_ablation_cpu.sh canonical, its "canonical" run).
# Network, data, epochs and recipe are configs/fcbv-cpu.yaml's; only the features differ.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-f-feat-canonical.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-f-feat-canonical
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-f-feat-canonical/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-f-feat-canonical/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.fcbv_net.FCBVNet
  init_args:
    features: runs/features-canonical/canonical/f_feat.pt
