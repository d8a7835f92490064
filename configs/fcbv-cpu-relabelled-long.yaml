# configs/fcbv-cpu-relabelled.yaml trained for 16 epochs instead of 8 (stack after configs/fcbv-cpu.yaml): does
# the round-3 model gain from more epochs on the same transitions? Its checkpoint after 8 epochs (epoch-7.ckpt) is the
# 8-epoch run's end state, for a comparison within one run.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-relabelled-long.yaml
trainer:
  max_epochs: 16             # our choice
  default_root_dir: runs/fcbv-cpu-relabelled-long
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-relabelled-long/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-relabelled-long/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # epoch-7.ckpt (epochs count from 0): the state an 8-epoch run ends in, as the learning rate decays per epoch whatever max_epochs
      init_args: {dirpath: runs/fcbv-cpu-relabelled-long/checkpoints, filename: "epoch-{epoch}", auto_insert_metric_name: false, every_n_epochs: 8, save_top_k: -1, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots: [data/cpu/oracle, data/cpu/self_supervised, data/cpu/relabelled]
