"""Where and how the update runs: device, compilation and precision, resolved from `train.*` and the machine.

`train.compile: auto` compiles the update when the run has enough updates to repay the one-off
compilation and a C++ compiler (CPU) or Triton (CUDA) is there; `train.precision: auto` uses bfloat16
only where the hardware computes it natively and the update is compiled (eagerly, at width 256, the
casts cost what bf16 saves). The resolved values, with the CPU model, torch's CPU capability and the
thread count, are recorded in every run's config.json, so runs from different machines can be
compared honestly.
"""

from __future__ import annotations

import functools
import math
import os
import platform
import shutil
from dataclasses import asdict, dataclass

import torch

from bsn.errors import BsnError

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


@functools.cache
def cpu_model() -> str:
    """The CPU's marketing name (Linux /proc/cpuinfo; elsewhere what platform knows)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


# Where Linux says how much CPU time a cgroup may use (module constants, so the tests can point them
# at files of their own).
CGROUP_V2_CPU_MAX = "/sys/fs/cgroup/cpu.max"  # "QUOTA PERIOD" or "max PERIOD"
CGROUP_V1_CPU_QUOTA = "/sys/fs/cgroup/cpu/cpu.cfs_quota_us"  # -1: unlimited
CGROUP_V1_CPU_PERIOD = "/sys/fs/cgroup/cpu/cpu.cfs_period_us"
PROC_STAT = "/proc/stat"


def usable_cores() -> int:
    """The cores this process may run on: its affinity mask (taskset, a container's cpuset), capped
    by a cgroup CPU quota (`docker --cpus`, a Kubernetes CPU limit), not every core the host has."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - macOS, Windows
        cores = os.cpu_count() or 1
    quota = _cgroup_cpu_quota()
    return max(1, min(cores, math.ceil(quota))) if quota is not None else cores


def _cgroup_cpu_quota() -> float | None:
    """CPUs' worth of time the cgroup may use (quota / period), None when unlimited or unknown."""
    for path, parse in ((CGROUP_V2_CPU_MAX, _quota_v2), (CGROUP_V1_CPU_QUOTA, _quota_v1)):
        try:
            with open(path) as f:
                text = f.read()
            if path == CGROUP_V1_CPU_QUOTA:
                with open(CGROUP_V1_CPU_PERIOD) as f:
                    text += " " + f.read()
        except OSError:
            continue
        return parse(text)
    return None


def _quota_v2(text: str) -> float | None:
    quota, _, period = text.strip().partition(" ")
    try:
        return int(quota) / int(period) if quota != "max" and int(period) > 0 else None
    except ValueError:
        return None


def _quota_v1(text: str) -> float | None:
    try:
        quota, period = (int(v) for v in text.split())
    except ValueError:
        return None
    return quota / period if quota > 0 and period > 0 else None


def _cpu_times(cpus: set[int]) -> tuple[int, int] | None:
    """(busy, total) jiffies since boot summed over the cores in `cpus`, from /proc/stat's per-core
    lines; None where there is no /proc/stat or it cannot be read."""
    busy = total = 0
    try:
        with open(PROC_STAT) as f:
            for line in f:
                name, *values = line.split()
                if not (name.startswith("cpu") and name[3:].isdigit() and int(name[3:]) in cpus):
                    continue
                # user nice system idle iowait irq softirq steal (guest time is already in user's)
                fields = [int(v) for v in values[:8]]
                if len(fields) < 4:
                    return None
                idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # waiting on I/O is not busy
                busy, total = busy + sum(fields) - idle, total + sum(fields)
    except (OSError, ValueError):
        return None
    return (busy, total) if total > 0 else None


def busy_cores(sample_s: float = 0.5) -> float:
    """How many of this process's usable cores other processes keep busy now: /proc/stat's per-core
    lines sampled over `sample_s` seconds, less this process's own CPU time meanwhile (Linux); the
    1-minute load average elsewhere, 0 where neither exists."""
    import time

    try:
        cpus = os.sched_getaffinity(0)
    except (AttributeError, OSError):  # pragma: no cover - macOS, Windows
        cpus = set(range(os.cpu_count() or 1))
    first, own, wall = _cpu_times(cpus), time.process_time(), time.monotonic()
    if first is None:
        try:
            return float(os.getloadavg()[0])
        except (AttributeError, OSError):  # pragma: no cover - Windows
            return 0.0
    time.sleep(sample_s)
    second = _cpu_times(cpus)
    if second is None or second[1] <= first[1]:
        return 0.0
    share = (second[0] - first[0]) / (second[1] - first[1])  # busy fraction of the cores' time
    mine = (time.process_time() - own) / max(time.monotonic() - wall, 1e-9)  # cores' worth we used
    return max(0.0, len(cpus) * share - mine)


def threads_per_worker(workers: int, cores: int | None = None, busy: float | None = None) -> tuple[int, str]:
    """torch threads for each of `workers` processes, and why: the cores this process may use, less
    those other processes keep busy (half a core or more counts as one), shared out. More threads
    than free cores is the expensive mistake (SB3's SAC on Walker2d ran 13x slower with 3 threads on
    2 cores); fewer only forgoes a little parallelism inside a small update."""
    cores = usable_cores() if cores is None else cores
    busy = busy_cores() if busy is None else busy
    taken = min(cores, math.floor(busy + 0.5))
    threads = max(1, (cores - taken) // max(1, workers))
    held = f", ~{taken} kept busy by other processes" if taken > 0 else ""
    return threads, f"{cores} cores{held}: {thread_count(threads)} per run"


def thread_count(threads: int) -> str:
    """'1 torch thread', '2 torch threads'."""
    return f"{threads} torch thread{'s' if threads > 1 else ''}"


def cpu_capability() -> str:
    """torch's CPU kernel level: DEFAULT, AVX2, AVX512 (ZVECTOR, ...)."""
    return torch.backends.cpu.get_cpu_capability()


def cpu_has_native_bf16() -> bool:
    """AMX tiles or AVX512-BF16: bf16 matmuls run on hardware instead of being emulated."""
    amx = getattr(torch.cpu, "_is_amx_tile_supported", None)
    avx512_bf16 = getattr(torch.cpu, "_is_avx512_bf16_supported", None)
    if amx is not None and avx512_bf16 is not None:
        return bool(amx() or avx512_bf16())
    return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())  # pragma: no cover - older torch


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
