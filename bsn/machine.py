"""The machine a run is on: the CPU's name and kernel level, whether it computes bf16 natively, the
cores this process may use (affinity, cgroup quota), how many other processes keep busy, and the
torch threads that leaves each worker. At the bottom of the layers: training, compare and the CLI
read it; it reads only the operating system (and torch, for the CPU's capabilities)."""

from __future__ import annotations

import functools
import math
import os
import platform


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
    import torch

    return torch.backends.cpu.get_cpu_capability()


def cpu_has_native_bf16() -> bool:
    """AMX tiles or AVX512-BF16: bf16 matmuls run on hardware instead of being emulated."""
    import torch

    amx = getattr(torch.cpu, "_is_amx_tile_supported", None)
    avx512_bf16 = getattr(torch.cpu, "_is_avx512_bf16_supported", None)
    if amx is not None and avx512_bf16 is not None:
        return bool(amx() or avx512_bf16())
    return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())  # pragma: no cover - older torch
