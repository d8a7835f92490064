# A coverage head fitted onto the zoo's fcbv-cpu v6 (layered on configs/fcbv-cpu.yaml): every
# other module keeps v6's weights and stays in eval mode, so the policy acts exactly as v6 until
# `selection.done_at_coverage` lets the head's estimate end an episode (docs/results.md, "Done
# from a coverage estimate"). Every transition records its coverage, so each is a label.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-coverage-probe.yaml
# Needs runs/f_feat-cpu.pt (`fcbv features export --ckpt checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt`)
# and the oracle's CPU-scale transitions (configs/collect/cpu-oracle.yaml). All numbers: our choices.
trainer:
  max_epochs: 4
  default_root_dir: runs/fcbv-cpu-coverage-probe
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {dirpath: runs/fcbv-cpu-coverage-probe/checkpoints, monitor: val/coverage_mae, mode: min, filename: best, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # last.ckpt: every epoch, for resuming
      init_args: {dirpath: runs/fcbv-cpu-coverage-probe/checkpoints, filename: last, enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
model:
  init_args:
    net:
      coverage_mlp: [32]           # one hidden layer on the heights' mean and spread (CoverageHead)
    lambda_coverage: 1000.0        # MSE of coverage (~1e-2 untrained) on the scale of the class term
    init_weights: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt
    trainable: [coverage_head]
    lr: 0.003
