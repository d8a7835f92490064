# The paper-scale campaign's table (scripts/paper_scale.sh, stage eval): the paper's five methods
# on seen and unseen tops, 20 trials each, at most 8 actions, N = 10,000 observed points, plus
# FCBV-Net on four times the oracle's transitions as a second FCBV-Net row, all on identical
# seeded starts in one run:
#   fcbv evaluate --config configs/eval/paper-scale.yaml --evaluate.device cuda:0 --evaluate.model_device cuda:0
# FCBV-Net and Sim-SF are trained on the same transitions (configs/fcbv-paper-relabelled.yaml,
# configs/sim-sf-paper-relabelled.yaml); UGM-PolicyTransfer uses the campaign's F_feat. Each
# learned method is its run's 100th epoch (last.ckpt, our choice: the checkpoint the campaign
# carries between GPU windows; best.ckpt, the lowest validation loss, stays on the machine).
# configs/eval/paper-scale-no-sim-sf.yaml leaves Sim-SF out.
methods:
  - {name: FCBV-Net, policy: fcbv, checkpoint: runs/fcbv-paper-relabelled/checkpoints/last.ckpt}
  - {name: FCBV-Net oracle 5200, policy: fcbv, checkpoint: runs/fcbv-paper-oracle-x4/checkpoints/last.ckpt}
  - {name: Sim-SF, policy: sim_sf, checkpoint: runs/sim-sf-paper-relabelled/checkpoints/last.ckpt}
  - {name: UGM-PolicyTransfer, policy: ugm, features: runs/f_feat.pt}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [seen, unseen]
trials: 20          # paper
max_actions: 8      # paper
seed: 0
batch_size: 20      # our choice: one condition's 20 starts in one batch on a GPU
out: runs/eval-paper-scale
paired_with: [Random, Sim-SF, FCBV-Net]   # the references, trial by trial
