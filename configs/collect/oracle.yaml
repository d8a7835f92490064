# The first round of the iterative recipe: 200 oracle-annotated transitions (paper: 200
# human-annotated configurations) on training garments. `fcbv collect --config configs/collect/oracle.yaml`
out: data/oracle
target: 200            # paper: 200 annotated actions to start with
policy: oracle
split: train
batch_size: 8          # our choice: environments simulated together, one shard per batch
max_steps: 4           # our choice: the oracle is done in about 3 actions
seed: 0
device: cpu            # cuda:0 batches many more environments per launch
