"""Step 5, training: the SAC/BSAC losses as pure functions (`losses`), the update that applies them,
written once (`update`, with its Adam step in `adam`), the agent that owns the networks and
optimisers (`agent`), where and how the update runs (`runtime`), the replay buffer, the
environments, deterministic evaluation, and the loop that ties them to a run directory (`trainer`)."""
