"""Networks: PointNet++ pieces, the frozen feature extractor, FCBV-Net and the Sim-SF baseline."""
