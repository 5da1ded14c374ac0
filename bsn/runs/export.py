"""Export a trained deterministic policy (observation in, env-unit action out) to ONNX or a torch.export
program (.pt2: `torch.export.load(path).module()(obs)`). TorchScript (torch.jit.trace), which torch
2.13 deprecates, is no longer written; .pt2 replaces it."""

from __future__ import annotations

from pathlib import Path

import torch

from bsn.errors import UsageError
from bsn.extras import require
from bsn.runs.inference import LoadedPolicy

FORMATS = ("onnx", "pt2")


def export_policy(policy: LoadedPolicy, fmt: str, out: Path) -> Path:
    """Write `policy`'s deterministic action map; the batch dimension stays dynamic."""
    if fmt == "torchscript":
        raise UsageError("torchscript export was replaced by pt2 (torch.export; torch deprecates torch.jit.trace)")
    if fmt not in FORMATS:
        raise UsageError(f"unknown format {fmt!r}; use one of {', '.join(FORMATS)}")
    if fmt == "onnx":
        require("onnx", "onnxscript", purpose="ONNX export")
    module = policy.deterministic
    example = torch.zeros(2, policy.actor.obs_dim)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with torch.no_grad():
        if fmt == "pt2":
            batch = torch.export.Dim("batch", min=1)
            program = torch.export.export(module, (example,), dynamic_shapes=({0: batch},))
            torch.export.save(program, str(out))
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
