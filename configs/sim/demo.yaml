# fcbv demo: only what differs from configs/sim/default.yaml (the SimConfig defaults), so the
# whole demo (Warp kernel compilation included) finishes well under 3 minutes on 2 CPU cores
# (measured with a cold kernel cache: about 35 s with --policy scripted, 55 s with the zoo's
# FCBV-Net on ONNX Runtime, 8 actions, while other jobs shared the cores).
garments:
  # 2.5 cm edges instead of 2 cm: ~2.1k instead of ~3.3k vertices per top, and the solver's cost
  # grows with the particle count. Coarser still (3.5 cm, ~1.1k vertices) is faster but the
  # stiffer coarse cloth barely crumples (coverage 0.97 after crumpling garment 460, seed 0)
  edge_length: 0.025
camera:
  # 5,000 instead of the paper's 10,000 points: the scripted policy reads only the mask, so
  # sampling fewer points just makes each observation cheaper
  num_points: 5000
