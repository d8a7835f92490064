# Ablation of configs/fcbv-cpu.yaml (stack after it): the value decoder's trunk gets a global
# level (PointNet++ segmentation's global set abstraction, propagated back to every point), so a
# point's Q and embedding can depend on the whole garment, not only on the 0.42 m around it.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-global.yaml
trainer:
  default_root_dir: runs/fcbv-cpu-global
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-global/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-global/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  class_path: fcbv.models.fcbv_net.FCBVNet
  init_args:
    net:
      decoder:
        global_mlp: [256, 256]   # our choice: as wide as the last set abstraction
        propagations:
          - {k: 1, mlp: [256]}     # the pooled vector to the 32 centres
          - {k: 3, mlp: [256]}
          - {k: 3, mlp: [128]}
          - {k: 3, mlp: [128, 64]}
