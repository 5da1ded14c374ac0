"""What torch's thread count costs when another process holds a core, for SB3 SAC and bsn, in one run.

    python benchmarks/bench_threads.py                # ~5 minutes on 2 cores; run it on an idle machine
    python benchmarks/bench_threads.py --steps 200    # quicker, noisier

Hopper-v5, one gradient update per environment step, batch 256, 256x256 networks: SB3 SAC and
bsn's hopper_1p (eager float32, so no compilation is timed). Each is timed with 1 thread, with as
many threads as the machine has cores (torch's own default), and with what bsn chooses
(`threads_per_worker`: the cores other processes leave free), first on the idle machine, then
beside `--busy` processes that each keep one core busy (a pure-Python loop, as another training
run would). Rates are medians over interleaved rounds of `--chunk` steps. This is the measurement
behind the default: more threads than free cores is the costly mistake.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import tempfile
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_speed import BsnRunner, Sb3Runner, steps_per_second  # noqa: E402

from bsn import machine  # noqa: E402


def _spin() -> None:  # pragma: no cover - runs in a child process
    while True:
        pass


class WithThreads:
    """A runner that sets torch's thread count before each round it runs."""

    def __init__(self, runner, threads: int):
        self.runner, self.threads = runner, threads

    def run(self, steps: int) -> None:
        torch.set_num_threads(self.threads)
        self.runner.run(steps)


def measure(runners: dict, counts: dict[str, int], steps: int, chunk: int) -> dict[str, float]:
    timed = {f"{name}, {label}": WithThreads(r, n) for name, r in runners.items() for label, n in counts.items()}
    return steps_per_second(timed, steps, chunk)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=400, help="timed environment steps per configuration")
    parser.add_argument("--chunk", type=int, default=100, help="steps per configuration per interleaved round")
    parser.add_argument("--busy", type=int, default=1, help="processes that each keep a core busy")
    args = parser.parse_args()
    cores = machine.usable_cores()
    print(f"CPU: {machine.cpu_model()} ({machine.cpu_capability()}), {cores} usable cores, torch {torch.__version__}")
    idle = machine.busy_cores(1.0)
    if idle >= 0.5:
        print(f"warning: ~{idle:.1f} cores are busy before the benchmark starts; the idle rows are not idle")
    with tempfile.TemporaryDirectory() as tmp:
        torch.set_num_threads(cores)
        runners = {
            "SB3 SAC": Sb3Runner("cpu"),
            "bsn hopper_1p": BsnRunner("hopper_1p", Path(tmp), "hopper_1p", "cpu", compile=False, precision="float32"),
        }
        rows = []
        chosen_idle, _ = machine.threads_per_worker(1)
        counts = {"1 thread": 1, f"{cores} threads (torch's default)": cores}
        rates = measure(runners, counts, args.steps, args.chunk)
        rows += [("idle", label, chosen_idle, rate) for label, rate in rates.items()]
        spinners = [multiprocessing.Process(target=_spin, daemon=True) for _ in range(args.busy)]
        for p in spinners:
            p.start()
        try:
            time.sleep(1.0)
            chosen, why = machine.threads_per_worker(1)
            counts = {f"{cores} threads (torch's default)": cores, f"{chosen} thread(s) (bsn's default)": chosen}
            if chosen != 1:
                counts["1 thread"] = 1
            rates = measure(runners, counts, args.steps, args.chunk)
            rows += [(f"{args.busy} core(s) busy", label, chosen, rate) for label, rate in rates.items()]
        finally:
            for p in spinners:
                p.terminate()
    print("\n| machine | runner, threads | steps/s | vs 1 thread on the idle machine |")
    print("|---|---|---:|---:|")
    for where, label, _, rate in rows:
        name = label.split(",")[0]
        base = next(r for w, lab, _, r in rows if w == "idle" and lab == f"{name}, 1 thread")
        print(f"| {where} | {label} | {rate:.0f} | {rate / base:.2f}x |")
    print(f"\nbsn chose {chosen_idle} thread(s) on the idle machine; beside {args.busy} busy core(s): {why}.")
    if os.cpu_count() and os.cpu_count() > cores:
        print(f"(this process may use {cores} of the machine's {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
