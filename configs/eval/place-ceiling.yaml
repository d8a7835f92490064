# How far a place head over the garment's points can carry a PickPlace: the oracle as it is (it
# lays a folded flap where it belongs, on bare table) against the oracle confined to the garment
# point nearest that place, laid there (PolicyConfig.place: point) or mirrored through it
# (place: mirror). Identical seeded starts; only PickPlace's place differs between the three.
#   fcbv evaluate --config configs/eval/place-ceiling.yaml
methods:
  - {name: Oracle, policy: oracle}
  - {name: Oracle place on garment point, policy: oracle, oracle_place: point}
  - {name: Oracle place mirrored, policy: oracle, oracle_place: mirror}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
out: runs/eval-place-ceiling
paired_with: [Oracle]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
