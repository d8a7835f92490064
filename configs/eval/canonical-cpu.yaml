# FCBV-Net fitted on the same 1,300 annotator transitions (configs/fcbv-cpu.yaml; collected and fitted
# in one GPU window) with the shipped drag-only F_feat and with the privileged upper bound of F_feat,
# each point's canonical coordinates (configs/fcbv-cpu-canonical.yaml), and the latter also on the
# transitions of the annotator with stand-ins for hidden landmarks (configs/collect/cpu-oracle-reach.yaml,
# collected on the 2-core CPU; configs/fcbv-cpu-canonical-oracle-reach.yaml), beside the zoo's v7 and
# random actions, on the CPU table's 20 unseen starts (seed 0; 2-core CPU):
#   fcbv evaluate --config configs/eval/canonical-cpu.yaml
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v7), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/7/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.90}}
  - {name: F_feat drag-only, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Canonical coordinates (privileged), policy: fcbv, checkpoint: runs/fcbv-cpu-canonical/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Canonical coordinates (privileged) + annotator stand-ins, policy: fcbv, checkpoint: runs/fcbv-cpu-canonical-oracle-reach/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Random, policy: random}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-canonical-cpu
paired_with: [F_feat drag-only, Canonical coordinates (privileged), Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
