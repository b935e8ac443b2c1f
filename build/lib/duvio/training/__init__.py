"""Training: the one Lightning fit helper and the callbacks of a run."""
