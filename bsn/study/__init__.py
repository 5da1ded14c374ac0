"""Step 7, studies: SB3 reference baselines, the results store, multi-seed comparisons
(`compare`) and their statistics and figures (`report`)."""
