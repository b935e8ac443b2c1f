# Only the checkpoint callback.
