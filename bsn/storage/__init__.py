"""A run's folder as storage, below training: its files and their formats (`run_dir`), checkpoints
and the learning curve drawn from its evaluations (`curve`). What is made from a finished run
(inference, export, codegen, video) is in bsn.runs, above training."""
