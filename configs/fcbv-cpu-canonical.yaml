# The privileged upper bound of F_feat at CPU scale (stack after configs/fcbv-cpu.yaml): each point's
# canonical coordinates (u, v, side) on the flat garment, which the simulator records with every
# transition and observation and no camera gives, stand where F_feat's features would: a perfect
# dense correspondence. Same network, data, epochs and recipe otherwise; it measures what a better
# F_feat could be worth. Needs transitions collected with them (any collection since they are
# recorded) and runs only on the simulator's observations; it does not export to ONNX.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-canonical.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-canonical
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-canonical/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-canonical/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.fcbv_net.FCBVNet
  init_args:
    features: null
    input_features: canonical
    net:
      decoder:
        in_channels: 6       # 3 (rgb) + 3 (u, v, side)
