"""Step 6, the run directory and what is made from it: its files (`run_dir`), checkpoints, a trained
policy loaded for use (`inference`), ONNX / TorchScript export, standalone code (`codegen`),
videos and learning-curve plots."""
