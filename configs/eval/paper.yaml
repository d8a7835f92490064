# The paper's table at paper scale: seen and unseen tops, 20 trials each, at most 8 actions.
#   fcbv evaluate --config configs/eval/paper.yaml
methods:
  - {name: FCBV-Net, policy: fcbv, checkpoint: runs/fcbv/checkpoints/best.ckpt}
  - {name: UGM-PolicyTransfer, policy: ugm, features: runs/f_feat.pt}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [seen, unseen]
trials: 20          # paper
max_actions: 8      # paper
seed: 0
batch_size: 20
out: runs/eval-paper
device: cuda:0
model_device: cuda:0
