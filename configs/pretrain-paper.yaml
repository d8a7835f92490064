# The paper-scale campaign's F_feat (scripts/paper_scale.sh, stage features): the drag-only stage
# of configs/pretrain-drag.yaml with its checkpoints at a fixed path, so a killed run resumes from
# runs/pretrain-paper/checkpoints/last.ckpt:
#   fcbv fit --config configs/pretrain.yaml --config configs/pretrain-drag.yaml --config configs/pretrain-paper.yaml
trainer:
  default_root_dir: runs/pretrain-paper
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/pretrain-paper/checkpoints, monitor: val/loss, mode: min, filename: best, enable_version_counter: false}   # best.ckpt: lowest validation loss
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/pretrain-paper/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
