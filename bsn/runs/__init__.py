"""Step 6, what is made from a finished run: a trained policy loaded for use (`inference`), ONNX and
torch.export files (`export`), standalone code (`codegen`) and videos. The run's folder itself (files,
checkpoints) is bsn.storage, below training."""
