# A self-supervised round by the zoo's fcbv-cpu v6 (stack after configs/collect/cpu-self-supervised.yaml):
# its own actions, half replaced by random ones, on training garments, labelled by what each
# really gained; four times the recipe's round 2 (examples/data_scale.sh).
out: data/cpu/self_supervised-v6
target: 1600           # our choice: 4 x the CPU recipe's 400
checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt
selection: {num_points: 1024, min_grasp_width: 0.40}   # as v6 is evaluated
seed: 12               # our choice: starts apart from the recipe's rounds (seeds 2 and 3)
