# The annotator with and without stand-ins for hidden landmarks, on the CPU table's starts (seed 0,
# 20 unseen tops, at most 8 actions): with landmark_reach 0.10 m (our choice) a hidden shoulder or
# hem corner is taken hold of by the visible cloth nearest to it in the flat pattern, instead of
# falling back to the next landmark pair (the sleeve cuffs last):
#   fcbv evaluate --config configs/eval/oracle-reach-cpu.yaml
methods:
  - {name: Oracle, policy: oracle}
  - {name: Oracle (landmark reach 0.10 m), policy: oracle, oracle: {landmark_reach: 0.10}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-oracle-reach-cpu
paired_with: [Oracle]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
