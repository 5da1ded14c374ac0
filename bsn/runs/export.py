"""Export a trained deterministic policy (observation in, env-unit action out) to ONNX or TorchScript."""

from __future__ import annotations

from pathlib import Path

import torch

from bsn.extras import require
from bsn.runs.inference import LoadedPolicy

FORMATS = ("onnx", "torchscript")


def export_policy(policy: LoadedPolicy, fmt: str, out: Path) -> Path:
    """Write `policy`'s deterministic action map; the batch dimension stays dynamic."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; use one of {', '.join(FORMATS)}")
    if fmt == "onnx":
        require("onnx", "onnxscript", purpose="ONNX export")
    module = policy.deterministic
    example = torch.zeros(2, policy.actor.obs_dim)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with torch.no_grad():
        if fmt == "torchscript":
            torch.jit.trace(module, example).save(str(out))
        else:
            torch.onnx.export(
                module,
                (example,),
                str(out),
                input_names=["obs"],
                output_names=["action"],
                dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}},
                dynamo=False,
            )
    return out
