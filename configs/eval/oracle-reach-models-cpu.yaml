# FCBV-Net fitted on the annotator's transitions with and without stand-ins for hidden landmarks
# (configs/fcbv-cpu.yaml on data/cpu/oracle, + configs/fcbv-cpu-oracle-reach.yaml on
# data/cpu/oracle-reach; both collected and fitted in one GPU window), the second also with the
# coverage head fitted onto it (configs/fcbv-cpu-oracle-reach-coverage-probe.yaml, Done at the
# same 0.90 as v7), beside the zoo's v7 and random actions, on the CPU table's 20 unseen starts
# (seed 0; 2-core CPU). Both annotators on these starts: docs/results/oracle-reach-cpu.
#   fcbv evaluate --config configs/eval/oracle-reach-models-cpu.yaml
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v7), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/7/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.90}}
  - {name: FCBV-Net oracle 1300, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle-reach 1300, policy: fcbv, checkpoint: runs/fcbv-cpu-oracle-reach/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle-reach 1300 + coverage head, policy: fcbv, checkpoint: runs/fcbv-cpu-oracle-reach-coverage-probe/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.90}}
  - {name: Random, policy: random}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-oracle-reach-models-cpu
paired_with: [FCBV-Net oracle 1300, FCBV-Net (zoo fcbv-cpu v7), Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
