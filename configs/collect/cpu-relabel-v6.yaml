# Oracle re-labels of configs/collect/cpu-self-supervised-v6.yaml's states (stack after
# configs/collect/cpu-relabel.yaml): the paper's 64 % share, the first 512 chosen.
source: data/cpu/self_supervised-v6
out: data/cpu/relabelled-v6
limit: 512             # our choice: half of the 64 % chosen (each re-label replays its episode)
