# The paper-scale campaign's re-labels (scripts/paper_scale.sh, stage round3): the oracle's actions
# in 64 % of the self-supervised round's states (configs/collect/paper-self-supervised.yaml),
#   fcbv data relabel --config configs/collect/paper-relabel.yaml --relabel.device cuda:0
source: data/paper/self_supervised
out: data/paper/relabelled
share: 0.64            # paper: 700 of ~1,100 states re-annotated
batch_size: 64         # our choice: one H100 batch
seed: 0
device: cpu            # scripts/paper_scale.sh passes --relabel.device
