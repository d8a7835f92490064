# Ablation of configs/fcbv-cpu.yaml (stack after it): X_in = rgb_norm || F_feat || centred xyz.
# The set abstractions see positions only relative to their centres, so without a global level
# no point's input says where on the garment it lies; the xyz-only ablation has that (and flings
# better from half-smoothed states), the F_feat model does not.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-f-feat-xyz.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-f-feat-xyz
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-f-feat-xyz/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-f-feat-xyz/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.fcbv_net.FCBVNet
  init_args:
    net:
      input_xyz: true
      decoder:
        in_channels: 70      # 3 (rgb) + 64 (F_feat) + 3 (xyz)
