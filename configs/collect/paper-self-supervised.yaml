# The paper-scale campaign's self-supervised round (scripts/paper_scale.sh, stage round2): the
# round-1 FCBV-Net (configs/fcbv.yaml + configs/fcbv-paper-oracle.yaml, trained on the oracle's
# 1,300) acts on training garments, half of its actions replaced by random ones, each
# transition labelled by what it really gained:
#   fcbv collect --config configs/collect/paper-self-supervised.yaml --collect.device cuda:0 --collect.model_device cuda:0
out: data/paper/self_supervised
target: 1100           # paper: ~1,100 self-supervised interactions
policy: model
checkpoint: runs/fcbv-paper-oracle/checkpoints/last.ckpt   # its 100th epoch: the campaign uses each run's last.ckpt, the one that travels
epsilon: 0.5           # our choice, as configs/collect/cpu-self-supervised.yaml: half random actions, whose outcomes span every grasp width
split: train
batch_size: 64         # our choice: one H100 batch, as configs/collect/paper-oracle.yaml
max_steps: 8           # as the evaluation's budget
seed: 2                # our choice: other starts than the oracle's (seed 0)
device: cpu            # scripts/paper_scale.sh passes --collect.device and --collect.model_device
