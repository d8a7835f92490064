"""Data: the oracle annotator (collector, shards, deformation pools and the DataModule follow)."""
