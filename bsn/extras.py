"""Optional dependencies: one clear line naming the extra to install when one is missing."""

from __future__ import annotations

import importlib
import importlib.util

from bsn.errors import BsnError

# module -> the bsn extra that installs it (pyproject.toml [project.optional-dependencies])
EXTRAS = {
    "onnx": "export",
    "onnxscript": "export",
    "onnxruntime": "export",
    "imageio": "video",
    "imageio_ffmpeg": "video",
    "stable_baselines3": "baselines",
    "sb3_contrib": "baselines",
    "ray": "ray",
}


class MissingExtra(BsnError, ImportError):
    """An optional package is not installed; the message says which extra brings it."""


def require(*modules: str, purpose: str) -> None:
    """Raise MissingExtra unless every module imports, e.g. require("onnx", purpose="ONNX export")."""
    for module in modules:
        if importlib.util.find_spec(module) is None:
            extra = EXTRAS[module]
            raise MissingExtra(f"{purpose} needs {module.replace('_', '-')}: pip install 'bsn[{extra}]'")
