# Four times the paper's oracle transitions (stack after configs/collect/paper-oracle.yaml): our
# annotator is free, so the campaign's second FCBV-Net row is trained on 5,200 of them
# (scripts/paper_scale.sh, stage x4). Collected into a copy of data/paper/oracle, so its first
# 1,300 episodes' transitions are those of the first row (a collection continues its folder):
#   fcbv collect --config configs/collect/paper-oracle.yaml --config configs/collect/paper-oracle-x4.yaml --collect.device cuda:0
out: data/paper/oracle-x4
target: 5200           # our choice: 4 x the paper's 1,300
