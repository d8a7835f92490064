# The CPU recipe's 1,300 oracle transitions by the annotator with stand-ins for hidden landmarks
# (stack after configs/collect/cpu-oracle.yaml): a hidden shoulder or hem corner is taken hold of
# by the visible cloth nearest to it in the flat pattern, within 0.10 m (our choice), instead of
# the oracle falling back to the sleeve cuffs, whose flings gain nothing on long sleeves
# (docs/results.md, "The annotator's cuff flings"). Same seeds, garments and budget.
#   fcbv collect --config configs/collect/cpu-oracle.yaml --config configs/collect/cpu-oracle-reach.yaml
out: data/cpu/oracle-reach
oracle:
  landmark_reach: 0.10
