"""Measured speed of duvio's pieces on this machine (``duvio-bench``): warm-up, repeats, medians."""
