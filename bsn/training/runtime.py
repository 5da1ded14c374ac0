"""Where and how the update runs: device, compilation and precision, resolved from `train.*` and the machine.

`train.compile: auto` compiles the update when the run has enough updates to repay the one-off
compilation and a C++ compiler (CPU) or Triton (CUDA) is there; `train.precision: auto` uses bfloat16
only where the hardware computes it natively and the update is compiled (eagerly, at width 256, the
casts cost what bf16 saves). The resolved values, with the CPU model, torch's CPU capability and the
thread count, are recorded in every run's config.json, so runs from different machines can be
compared honestly.
"""

from __future__ import annotations

import os
import platform
import shutil
from dataclasses import asdict, dataclass

import torch

from bsn.errors import BsnError
from bsn.machine import cpu_capability, cpu_has_native_bf16, cpu_model

# Updates a run must plan before `compile: auto` compiles. From benchmarks/bench_speed.py's break-even
# (the first compiled update's time over the time each compiled update saves): ~3,000-5,000 updates with
# a warm Inductor cache on the Sapphire Rapids and AVX2 machines; a cold cache takes up to ~40 s, about
# 10,000. Twice that, so a short run (the tests, `bsn demo`'s 7,000 updates) never waits for a compiler
# it cannot repay, and a 100k-step run (95,000 updates) always compiles.
COMPILE_MIN_UPDATES = 20_000

# What bf16 costs where it is emulated (AMD EPYC, AVX2 only, 2 threads: a compiled Hopper update
# ~150 ms instead of ~10 ms in float32).
EMULATED_BF16_COST = "about 15x slower updates"


class DeviceError(BsnError):
    """A requested device or mode cannot run on this machine."""


@dataclass(frozen=True)
class Runtime:
    """What actually runs, as recorded in config.json."""

    device: str  # "cpu" or "cuda"
    compile: bool
    compile_reason: str
    precision: str  # "float32" or "bfloat16"
    precision_reason: str
    native_bf16: bool
    cpu_model: str
    cpu_capability: str
    threads: int
    gpu: str | None = None

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def torch_device(self) -> torch.device:
        return torch.device(self.device)


def native_bf16(device: str) -> bool:
    if device == "cuda":
        return bool(torch.cuda.is_bf16_supported())
    return cpu_has_native_bf16()


def resolve_device(request: str) -> str:
    """'auto' -> cuda when a GPU is usable, else cpu. 'cuda' without one is an error."""
    if request == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if request == "cuda" and not torch.cuda.is_available():
        raise DeviceError(
            "--device cuda: no CUDA device is available here (torch "
            f"{torch.__version__}{', a CPU-only build' if torch.version.cuda is None else ''}); use --device cpu or auto"
        )
    if request not in ("cpu", "cuda"):
        raise DeviceError(f"unknown device {request!r}; use auto, cpu or cuda")
    return request


def compiler_missing(device: str) -> str | None:
    """Why torch.compile cannot work here, or None when it should."""
    if not torch._dynamo.is_dynamo_supported():
        return f"torch.compile does not support Python {platform.python_version()}"
    if device == "cuda":
        try:
            import triton  # noqa: F401
        except ImportError:
            return "Triton is not installed"
        return None
    compilers = [os.environ.get("CXX"), "g++", "c++", "clang++"]
    if not any(c and shutil.which(c) for c in compilers):
        return "no C++ compiler found (g++, c++ or clang++; or set CXX)"
    return None


def resolve(compile: bool | str, precision: str, device: str = "auto", planned_updates: int | None = None) -> Runtime:
    """Resolve `train.compile`, `train.precision` and `train.device` for a run that will do
    `planned_updates` gradient updates (None: unknown, e.g. an agent built outside a trainer)."""
    device = resolve_device(device)
    if compile == "auto":
        missing = compiler_missing(device)
        if missing:
            do_compile, compile_reason = False, f"auto: eager, {missing}"
        elif planned_updates is None:
            do_compile, compile_reason = False, "auto: eager, the number of updates is not known"
        elif planned_updates < COMPILE_MIN_UPDATES:
            do_compile = False
            compile_reason = (
                f"auto: eager, {planned_updates:,} updates are too few to repay compiling "
                f"(it pays from about {COMPILE_MIN_UPDATES:,})"
            )
        else:
            do_compile, compile_reason = True, f"auto: compiled, {planned_updates:,} updates repay compiling"
    else:
        do_compile, compile_reason = bool(compile), "set in the spec"
    native = native_bf16(device)
    hardware = "this GPU" if device == "cuda" else f"this CPU ({cpu_model()}, {cpu_capability()})"
    if precision == "auto":
        if native and do_compile:
            precision, precision_reason = "bfloat16", f"auto: bfloat16, native on {hardware} and the update is compiled"
        elif native:
            precision, precision_reason = "float32", "auto: float32, bfloat16 pays only in the compiled update"
        else:
            precision, precision_reason = "float32", f"auto: float32, bfloat16 is not native on {hardware}"
    else:
        precision_reason = "set in the spec"
        if precision == "bfloat16" and not native:
            precision_reason += f"; WARNING: bfloat16 is emulated on {hardware}, {EMULATED_BF16_COST}"
    gpu = torch.cuda.get_device_name() if device == "cuda" else None
    return Runtime(
        device=device,
        compile=do_compile,
        compile_reason=compile_reason,
        precision=precision,
        precision_reason=precision_reason,
        native_bf16=native,
        cpu_model=cpu_model(),
        cpu_capability=cpu_capability(),
        threads=torch.get_num_threads(),
        gpu=gpu,
    )


def for_config(cfg, planned_updates: int | None = None) -> Runtime:
    """`resolve` with a TrainConfig's compile, precision and device."""
    return resolve(cfg.compile, cfg.precision, cfg.device, planned_updates)
