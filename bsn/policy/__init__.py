"""Step 4, the networks: batched MLPs (`networks`), the factorized BSN actor (`actor`) and the
twin Q and V critics (`critics`), built from a StrategyGraph."""
