# Ablation of configs/fcbv-cpu.yaml (stack after it): F_feat's network with freshly drawn weights,
# frozen, in place of the pre-trained F_feat, so the value of pre-training is measured at equal data.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-random.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-random
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-random/checkpoints, monitor: val/loss, mode: min, save_last: true, filename: "{epoch}-{val/loss:.3f}", auto_insert_metric_name: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.fcbv_net.FCBVNet
  init_args:
    input_features: random
    features_seed: 0
