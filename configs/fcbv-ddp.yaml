# FCBV-Net on several GPUs of one host with Lightning's DDP: configs/fcbv.yaml plus the lines
# below (`fcbv fit --config configs/fcbv.yaml --config configs/fcbv-ddp.yaml`). Each process reads
# its share of every epoch (Lightning's distributed sampler), so the per-GPU batch stays the
# paper's 8 and the effective batch is 8 x devices; the learning rate is left at the paper's value
# (our choice: no linear scaling, so 1 and N GPUs follow the same curve per sample seen).
trainer:
  devices: 4
  strategy: ddp
  sync_batchnorm: true      # batch statistics over all GPUs, as one large batch
  default_root_dir: runs/fcbv-ddp
