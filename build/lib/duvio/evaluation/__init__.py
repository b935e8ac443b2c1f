"""Evaluation: whole-sequence trajectories, baselines, metrics, TUM files, the dehazer's image metrics, tables."""
