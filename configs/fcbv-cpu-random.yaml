# Ablation of configs/fcbv-cpu.yaml (stack after it): F_feat's network with freshly drawn weights,
# frozen, in place of the pre-trained F_feat, so the value of pre-training is measured at equal data.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-random.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-random
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-random/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-random/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.fcbv_net.FCBVNet
  init_args:
    input_features: random
    features_seed: 0
