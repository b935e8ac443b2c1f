# No logger (the metrics still reach the progress bar and the checkpoint callback).
