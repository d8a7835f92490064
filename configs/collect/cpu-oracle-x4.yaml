# Four times the CPU recipe's oracle transitions (stack after configs/collect/cpu-oracle.yaml): the
# oracle costs nothing but simulation, so does FCBV-Net at CPU scale gain from more of it?
# Collected into a copy of data/cpu/oracle, the first 1,300 are those transitions themselves
# (a collection resumes where its folder stops; examples/data_scale.sh).
out: data/cpu/oracle-x4
target: 5200           # our choice: 4 x the paper's 1,300
