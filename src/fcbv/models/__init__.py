"""Networks: PointNet++ pieces, the frozen feature extractor, FCBV-Net and its baselines."""
