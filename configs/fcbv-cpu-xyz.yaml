# Ablation of configs/fcbv-cpu.yaml (stack after it): no F_feat; each point's centred coordinates
# fill the feature channels (X_in = rgb_norm || xyz, 6 channels), so the value of the features
# is measured at equal data.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-xyz.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-xyz
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-xyz/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-xyz/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.fcbv_net.FCBVNet
  init_args:
    input_features: xyz
    net:
      decoder:
        in_channels: 6       # 3 (rgb) + 3 (xyz)
