"""From network outputs to actions, behind one interface for every back end.

A back end turns an observation into scores: primitive logits, per-head Q maps and descriptors
per point, and NN_Q values of descriptor pairs. :mod:`fcbv.policy.select` then picks the action
in numpy (the same code for torch and ONNX Runtime): the most likely primitive, candidate points
from the Q maps of its two heads (spread over the garment by non-maximum suppression, top-k or
sampled), every candidate pair scored by NN_Q, and the best pair (deterministic argmax; Fling
and Drag grippers at least ``PolicyConfig.min_grasp_width`` apart in 3D).
``SelectingPolicy.act(observation) -> Action``, or ``act(observations) -> list[Action]`` for a
list: the :class:`fcbv.policy.base.Policy` call every rollout makes. The Sim-SF baseline's
:class:`ImageSelectingPolicy` does the same over the pixels of the garment mask.
"""

from fcbv.policy.select import ImageScoringBackend, ImageSelectingPolicy, PolicyConfig, ScoringBackend, SelectingPolicy

__all__ = ["ImageScoringBackend", "ImageSelectingPolicy", "PolicyConfig", "ScoringBackend", "SelectingPolicy"]
