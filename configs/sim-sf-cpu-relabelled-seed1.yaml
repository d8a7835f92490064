# configs/sim-sf-cpu-relabelled.yaml with another seed (stack after both): the same transitions and
# budget, other initial weights, batch order and augmentation draws, so the spread of one training
# run is measured beside the comparison with FCBV-Net.
#   fcbv fit --config configs/sim-sf-cpu.yaml --config configs/sim-sf-cpu-relabelled.yaml --config configs/sim-sf-cpu-relabelled-seed1.yaml
seed_everything: 1
trainer:
  default_root_dir: runs/sim-sf-cpu-relabelled-s1
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/sim-sf-cpu-relabelled-s1/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/sim-sf-cpu-relabelled-s1/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
