# configs/eval/paper-scale.yaml without Sim-SF (stack after it; scripts/paper_scale.sh with
# SIM_SF=0): at paper scale Sim-SF's ResNeXt-50 checkpoint (105.7 M parameters, 403 MB of
# weights) cannot travel between short GPU windows (docs/training.md, "The paper-scale campaign").
#   fcbv evaluate --config configs/eval/paper-scale.yaml --config configs/eval/paper-scale-no-sim-sf.yaml
methods:
  - {name: FCBV-Net, policy: fcbv, checkpoint: runs/fcbv-paper-relabelled/checkpoints/last.ckpt}
  - {name: FCBV-Net oracle 5200, policy: fcbv, checkpoint: runs/fcbv-paper-oracle-x4/checkpoints/last.ckpt}
  - {name: UGM-PolicyTransfer, policy: ugm, features: runs/f_feat.pt}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
paired_with: [Random, FCBV-Net]
