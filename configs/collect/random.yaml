# Random valid actions on training garments (exploration data, and the Random baseline's behaviour).
out: data/random
target: 200
policy: random
split: train
batch_size: 8
max_steps: 4
seed: 1
device: cpu
