# NN_Q refitted on branching data (layered on configs/fcbv-cpu.yaml): the zoo's fcbv-cpu v7 with
# every module but the pair head frozen (its Q maps, embeddings, primitive and coverage heads stay
# v7's to the bit), trained on configs/collect/cpu-branch.yaml's transitions, where each state's
# executed pair and 8 alternatives carry the reward each really got (docs/training.md,
# "Counterfactual pairs"). All numbers: our choices.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-branch-value.yaml
trainer:
  max_epochs: 6
  default_root_dir: runs/fcbv-cpu-branch-value
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-branch-value/checkpoints, monitor: val/value, mode: min, filename: best, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-branch-value/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  init_args:
    net:
      coverage_mlp: [32]           # v7's coverage head (frozen here)
    lambda_coverage: 1000.0
    init_weights: checkpoints/fcbv-cpu/7/fcbv-cpu.ckpt
    trainable: [pair_head]
    lr: 0.001
data:
  init_args:
    roots: [data/cpu/branch]
