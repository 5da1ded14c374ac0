"""Step 5, training: the SAC/BSAC losses as pure functions (`losses`), the update that applies them
(`agent`, compiled form in `compiled_update`), the replay buffer, the environments, deterministic
evaluation, and the loop that ties them to a run directory (`trainer`)."""
