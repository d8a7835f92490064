# Eight times the CPU recipe's oracle transitions (stack after configs/collect/cpu-oracle.yaml):
# the step after configs/collect/cpu-oracle-x4.yaml, since four times as many raised FCBV-Net at
# CPU scale (docs/training.md, "More data"). Collected into a copy of data/cpu/oracle-x4, so the
# first 5,200 are those transitions themselves (examples/data_scale.sh with X8=1).
out: data/cpu/oracle-x8
target: 10400          # our choice: 8 x the paper's 1,300
