# The zoo's fcbv-cpu and random actions on public real-garment meshes beside the procedural tops:
# the six meshes of docs/garments.md ("Public real-garment meshes"; fetch them with the sources
# benchmarks/real_meshes.py names into a folder, hem-to-collar axis y), one start each, and 6
# seen and 6 unseen procedural starts. Starts that crumple at or above 0.8 are crumpled again.
#   fcbv evaluate --config configs/eval/meshes-cpu.yaml --evaluate.meshes MESH_FOLDER
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Random, policy: random}
conditions: [seen, unseen]
meshes_up_axis: y
trials: 6
max_actions: 8
seed: 0
batch_size: 3
workers: 2
out: runs/eval-meshes-cpu
paired_with: [Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
