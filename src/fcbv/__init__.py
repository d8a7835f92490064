"""fcbv: robotic garment smoothing with feature-conditioned bimanual value prediction."""

__version__ = "0.1.0"
