"""Training speed of bsn against Stable-Baselines3 SAC, measured in one run.

    python benchmarks/bench_speed.py                 # the README tables (10-15 minutes on 2 cores)
    python benchmarks/bench_speed.py --steps 500     # quicker, noisier
    python benchmarks/bench_speed.py --device cuda   # networks and update on the GPU (SB3 too)

Prints the CPU model, torch's CPU capability and whether bf16 is native; rows in bf16 are left out
where it is emulated (--emulated-bf16 keeps them: about 15x slower).
Part 1: environment steps per second on Hopper-v5 after warm-up, one gradient update per step,
batch 256, 256x256 networks, for bsn SAC (hopper_1p), bsn BSAC (hopper_3p) and SB3 SAC, with the
same number of torch threads, advanced in interleaved rounds of --chunk steps (the median round
counts). Each bsn spec runs with its defaults (no speed flags: `compile: auto`, `precision: auto`,
as a 100,000-step run resolves them), eagerly in float32, compiled in float32, and compiled in bf16.
Then the whole 100,000-step run each would make, from the measured parts: 5,000 random warm-up steps,
the first update (the compilation, when compiled) and 95,000 steps at the measured rate; and the
break-even of compiling (how many updates repay the first update's compilation), from which
`compile: auto` takes its threshold (bsn/training/runtime.py).
Part 2: time of one update for walker2d_5p (separate and shared trunks, and the shared
trunk with 32-wide heads) against walker2d_1p, beside the ratio of their floating-point operations (counted by
torch.utils.flop_counter on the same update, eagerly), in eager and compiled mode.
Part 3: float32 against bfloat16 matmuls at 1024x1024, where the matmuls dominate.
Part 4: CrossQ on Hopper-v5: bsn's `train.algorithm: crossq` (specs/crossq/hopper_1p_crossq.yaml with
no speed flags) against sb3-contrib's CrossQ with the same critic width (--crossq-widths, default
256 512 1024), both with a 256x256 actor, batch 256, UTD 1, steps/s after warm-up, interleaved.
Part 5: what a CrossQ step costs against a SAC step, per env (--envs): bsn's SAC-1P (specs/ENV_1p)
against bsn's crossq (specs/crossq/ENV_1p_crossq), both with no speed flags, interleaved, so the
study can set CrossQ against SAC at equal compute (`python benchmarks/equal_cost.py`).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

import bsn
from bsn import machine
from bsn.training import runtime
from bsn.training.agent import BSACAgent
from bsn.training.buffer import ReplayBuffer
from bsn.training.trainer import Trainer, resolve_runtime

SPECS = Path(__file__).resolve().parent.parent / "specs"
RUN_STEPS = 100_000  # the run the "defaults" rows stand for
WARMUP = 5_000  # random steps before updates start: bsn's default and SB3's learning_starts here
ONE_TACTIC_SPECS = {"Hopper-v5": "hopper", "Walker2d-v5": "walker2d", "Humanoid-v5": "humanoid"}  # part 5


class BsnRunner:
    """A bsn Trainer for a RUN_STEPS run, stepped in chunks through its public `advance`."""

    def __init__(self, spec_name: str, tmp: Path, label: str, device: str, **speed):
        spec = bsn.load_spec(SPECS / f"{spec_name}.yaml")
        never = 10**9
        overrides = {"eval_every": never, "checkpoint_every": never, "log_every": never, "device": device, **speed}
        spec = bsn.spec.apply_overrides(spec, overrides)
        assert spec.train.random_steps == spec.train.learning_starts == WARMUP
        run_dir = tmp / label.replace(" ", "_").replace(",", "")
        runtime = resolve_runtime(spec.train, RUN_STEPS, 0, threads=None, log=lambda *_: None)
        self.trainer = Trainer(spec, run_dir, seed=0, total_steps=RUN_STEPS, progress=False, runtime=runtime)
        self.runtime = self.trainer.runtime
        start = time.perf_counter()
        self.run(WARMUP - 1)  # random actions fill the buffer; the next step is the first with an update
        self.warmup_s = time.perf_counter() - start
        start = time.perf_counter()
        self.run(1)
        self.first_update_s = time.perf_counter() - start  # includes the compilation, if any
        if self.trainer.agent.compile_error:  # a "compiled" row must not time the eager fallback
            raise SystemExit(f"torch.compile failed: {self.trainer.agent.compile_error}")
        self.run(20)  # a few updates so allocators settle

    def run(self, steps: int) -> None:
        self.trainer.advance(steps)


class Sb3Runner:
    """An SB3 model on Hopper-v5 with bsn's batch and UTD, warmed up, advanced by repeated learn() calls:
    SB3 SAC with bsn's 256x256 networks, or with `crossq_width` sb3-contrib's CrossQ with critics that
    wide (its defaults otherwise: lr 1e-3, policy delay 3, batch renorm in actor and critics)."""

    def __init__(self, device: str, crossq_width: int | None = None):
        import gymnasium as gym

        if crossq_width is None:
            from stable_baselines3 import SAC as algorithm

            net_arch = [256, 256]
        else:
            from sb3_contrib import CrossQ as algorithm

            net_arch = {"pi": [256, 256], "qf": [crossq_width, crossq_width]}
        self.model = algorithm(
            "MlpPolicy",
            gym.make("Hopper-v5"),
            learning_starts=WARMUP,
            batch_size=256,
            train_freq=1,
            gradient_steps=1,
            seed=0,
            device=device,
            policy_kwargs={"net_arch": net_arch},
        )
        start = time.perf_counter()
        self.run(WARMUP)
        self.warmup_s, self.first_update_s = time.perf_counter() - start, 0.0
        self.run(20)

    def run(self, steps: int) -> None:
        self.model.learn(steps, reset_num_timesteps=False)


def steps_per_second(runners: dict[str, object], steps: int, chunk: int) -> dict[str, float]:
    """Median rate (steps, or updates, per second) over interleaved chunks: every runner advances `chunk` steps per round, so a
    slow spell of the machine hits all of them alike instead of whichever ran at that moment."""
    rates: dict[str, list[float]] = {name: [] for name in runners}
    for _ in range(max(1, steps // chunk)):
        for name, runner in runners.items():
            start = time.perf_counter()
            runner.run(chunk)
            rates[name].append(chunk / (time.perf_counter() - start))
    return {name: float(np.median(r)) for name, r in rates.items()}


def whole_run_seconds(runner, rate: float) -> float:
    """A RUN_STEPS run from its measured parts: warm-up, the first update, the rest at `rate`."""
    return runner.warmup_s + runner.first_update_s + (RUN_STEPS - WARMUP - 1) / rate


class UpdateRunner:
    """One agent's update step on synthetic batches, with its FLOPs counted once."""

    def __init__(
        self,
        spec_name: str,
        trunk: str,
        precision: str = "float32",
        obs_dim: int = 17,
        hidden: int | None = None,
        compile: bool = False,
        head_hidden: int | None = None,
        device: str = "cpu",
    ):
        from torch.utils.flop_counter import FlopCounterMode

        spec = bsn.load_spec(SPECS / f"{spec_name}.yaml")
        spec.policy.trunk = trunk
        spec.train.precision = precision
        spec.train.compile = compile
        spec.train.device = device
        if hidden:
            spec.policy.hidden = spec.train.critic_hidden = [hidden, hidden]
        if head_hidden:
            spec.policy.head_hidden = [head_hidden]
        graph = bsn.resolve(spec)
        torch.manual_seed(0)
        self.agent = BSACAgent(graph, obs_dim, spec.policy, spec.train)
        buffer = ReplayBuffer(4096, obs_dim, graph.action_dim, device=self.agent.device)
        for _ in range(4096):
            obs, next_obs = np.random.randn(obs_dim), np.random.randn(obs_dim)
            buffer.add(obs, np.random.uniform(-1, 1, graph.action_dim), 1.0, next_obs, False)
        self.batches = [buffer.sample(256) for _ in range(64)]
        self.done = 0
        self.run(10)
        self.flops = None  # compiled kernels bypass the counter: the eager twin's count applies
        if not compile:
            counter = FlopCounterMode(display=False)
            with counter:
                self.run(1)
            self.flops = float(counter.get_total_flops())

    def run(self, updates: int) -> None:
        for _ in range(updates):
            self.agent.update(self.batches[self.done % len(self.batches)])
            self.done += 1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1500, help="timed environment steps per configuration")
    parser.add_argument("--chunk", type=int, default=250, help="steps per configuration per interleaved round")
    parser.add_argument("--updates", type=int, default=300, help="timed updates per configuration in part 2")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    parser.add_argument("--emulated-bf16", action="store_true", help="time bf16 rows even where bf16 is emulated")
    parser.add_argument(
        "--part", type=int, nargs="*", default=[1, 2, 3, 4], help="which parts to run (part 5 only when named)"
    )
    parser.add_argument("--crossq-widths", type=int, nargs="*", default=[256, 512, 1024], help="part 4's critic widths")
    parser.add_argument(
        "--envs", nargs="*", default=list(ONE_TACTIC_SPECS), choices=list(ONE_TACTIC_SPECS), help="part 5's envs"
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    device = runtime.resolve_device(args.device)
    native = runtime.native_bf16(device)
    bf16 = native or args.emulated_bf16
    where = torch.cuda.get_device_name() if device == "cuda" else "no GPU"
    print(
        f"CPU: {machine.cpu_model()}, torch CPU capability {machine.cpu_capability()}, native bf16 on {device}: "
        f"{'yes' if native else 'no (bf16 rows ' + ('emulated' if bf16 else 'left out') + ')'}; {where}"
    )
    print(f"torch {torch.__version__}, {args.threads} threads, {args.steps} timed steps after {WARMUP} warm-up steps")
    if 1 in args.part:
        part1(args, device, bf16)
    if 2 in args.part:
        part2(args, device, bf16)
    if 3 in args.part and bf16:
        part3(args, device)
    if 4 in args.part:
        part4(args, device)
    if 5 in args.part:
        part5(args, device)


def part1(args, device: str, bf16: bool) -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        runners = {"SB3 SAC": Sb3Runner(device)}
        for name in ("hopper_1p", "hopper_3p"):
            rows = {
                f"bsn {name}, defaults": {},
                f"bsn {name}, eager": {"compile": False, "precision": "float32"},
                f"bsn {name}, compiled": {"compile": True, "precision": "float32"},
            }
            if bf16:
                rows[f"bsn {name}, compiled, bf16"] = {"compile": True, "precision": "bfloat16"}
            for label, speed in rows.items():
                runners[label] = BsnRunner(name, Path(tmp), label, device, **speed)
        rates = steps_per_second(runners, args.steps, args.chunk)
    sb3 = rates["SB3 SAC"]
    sb3_run = whole_run_seconds(runners["SB3 SAC"], sb3)
    print(f"\n| Hopper-v5, UTD 1, batch 256, 256x256 | steps/s | vs SB3 SAC | {RUN_STEPS:,}-step run | vs SB3 SAC |")
    print("|---|---:|---:|---:|---:|")
    for name, rate in rates.items():
        whole = whole_run_seconds(runners[name], rate)
        print(f"| {name} | {rate:.0f} | {rate / sb3:.2f}x | {whole / 60:.1f} min | {sb3_run / whole:.2f}x |")
    print()
    for name, runner in runners.items():
        if isinstance(runner, BsnRunner):
            r = runner.runtime
            print(
                f"{name}: {'compiled' if r.compile else 'eager'} {r.precision}; warm-up {runner.warmup_s:.1f} s, "
                f"first update {runner.first_update_s:.1f} s"
            )
    for name in ("hopper_1p", "hopper_3p"):
        for mode in ("compiled", "compiled, bf16"):
            label = f"bsn {name}, {mode}"
            if label not in rates:
                continue
            saved = 1 / rates[f"bsn {name}, eager"] - 1 / rates[label]  # seconds per step
            # The first runner of a configuration compiles it; later ones with the same graph (the
            # defaults row resolves to one of these) reuse dynamo's cache: take the largest first update.
            mode_of = lambda r: (r.runtime.compile, r.runtime.precision)  # noqa: E731
            same = [r for r in runners.values() if isinstance(r, BsnRunner) and mode_of(r) == mode_of(runners[label])]
            paid = max(r.first_update_s for r in same if r.trainer.spec.name == name)
            breakeven = f"{paid / saved:,.0f} updates" if saved > 0 else "never (no faster)"
            print(f"break-even of {label} against eager float32: {breakeven} ({paid:.1f} s to compile)")


def part4(args, device: str) -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        runners: dict[str, object] = {}
        for width in args.crossq_widths:
            runners[f"SB3 CrossQ {width}"] = Sb3Runner(device, crossq_width=width)
            runners[f"bsn crossq {width}"] = BsnRunner(
                "crossq/hopper_1p_crossq", Path(tmp), f"crossq {width}", device, critic_hidden=[width, width]
            )
        rates = steps_per_second(runners, args.steps, args.chunk)
    print("\n| Hopper-v5 CrossQ, critics W x W, actor 256x256 | steps/s | bsn vs SB3 at W | 100,000-step run |")
    print("|---|---:|---:|---:|")
    for width in args.crossq_widths:
        sb3, ours = rates[f"SB3 CrossQ {width}"], rates[f"bsn crossq {width}"]
        for name, rate in ((f"SB3 CrossQ {width}", sb3), (f"bsn crossq {width}", ours)):
            whole = whole_run_seconds(runners[name], rate)
            ratio = f"{ours / sb3:.2f}x" if name.startswith("bsn") else ""
            print(f"| {name} | {rate:.0f} | {ratio} | {whole / 60:.1f} min |")
    for width in args.crossq_widths:
        r = runners[f"bsn crossq {width}"].runtime
        print(f"bsn crossq {width}: {'compiled' if r.compile else 'eager'} {r.precision} (no speed flags)")


def part5(args, device: str) -> None:
    import tempfile

    print(
        "\n| bsn 1P, no speed flags | SAC steps/s | crossq steps/s | crossq's cost per step vs SAC's | 100,000 steps: SAC / crossq |"
    )
    print("|---|---:|---:|---:|---:|")
    for env in args.envs:
        stem = ONE_TACTIC_SPECS[env]
        with tempfile.TemporaryDirectory() as tmp:
            runners = {
                "sac": BsnRunner(f"{stem}_1p", Path(tmp), "sac", device),
                "crossq": BsnRunner(f"crossq/{stem}_1p_crossq", Path(tmp), "crossq", device),
            }
            rates = steps_per_second(runners, args.steps, args.chunk)
        runs = {name: whole_run_seconds(runners[name], rate) / 60 for name, rate in rates.items()}
        print(
            f"| {env} | {rates['sac']:.0f} | {rates['crossq']:.0f} | {rates['sac'] / rates['crossq']:.2f}x "
            f"| {runs['sac']:.0f} / {runs['crossq']:.0f} min |"
        )
        for name, runner in runners.items():
            r = runner.runtime
            print(f"  {env} {name}: {'compiled' if r.compile else 'eager'} {r.precision} (no speed flags)")


def part2(args, device: str, bf16: bool) -> None:
    print(
        "\n| update cost (walker2d, batch 256) | ms/update | time vs 1P (same mode) | FLOPs vs 1P | time ratio / FLOP ratio |"
    )
    print("|---|---:|---:|---:|---:|")
    modes = {"": ("float32", False), ", compiled": ("float32", True)}
    if bf16:
        modes[", compiled, bf16"] = ("bfloat16", True)
    updaters, flops, base = {}, {}, {}
    # The last row: the shared trunk with 32-wide heads (1.14x SAC-1P's FLOPs instead of 1.28x), to see
    # how much of its cost is the heads' arithmetic and how much its sequential levels.
    rows = [
        ("walker2d_1p", "separate", None, "walker2d_1p"),
        ("walker2d_5p", "separate", None, "walker2d_5p separate trunk"),
        ("walker2d_5p", "shared", None, "walker2d_5p shared trunk"),
        ("walker2d_5p", "shared", 32, "walker2d_5p shared trunk, 32-wide heads"),
    ]
    for mode, (precision, compiled) in modes.items():
        for spec_name, trunk, head_hidden, name in rows:
            label = name + mode
            updaters[label] = UpdateRunner(
                spec_name, trunk, precision, compile=compiled, head_hidden=head_hidden, device=device
            )
            # FLOPs are counted on the eager row (compiled kernels bypass the counter); each row is
            # compared with the 1P row of its own mode.
            flops[label] = flops.get(label.removesuffix(mode)) or updaters[label].flops
            base[label] = f"walker2d_1p{mode}"
    per_second = steps_per_second(updaters, args.updates, max(1, args.updates // 6))
    for label, rate in per_second.items():
        t, f = 1 / rate, flops[label]
        base_t, base_f = 1 / per_second[base[label]], flops[base[label]]
        print(
            f"| {label} | {t * 1e3:.2f} | {t / base_t:.2f}x | {f / base_f:.2f}x | {(t / base_t) / (f / base_f):.2f} |"
        )


def part3(args, device: str) -> None:
    print("\n| update time, walker2d_1p with 1024x1024 networks | ms/update | vs float32 |")
    print("|---|---:|---:|")
    wide = {p: UpdateRunner("walker2d_1p", "separate", p, hidden=1024, device=device) for p in ("float32", "bfloat16")}
    wide_rate = steps_per_second(wide, max(6, args.updates // 10), max(1, args.updates // 60))
    for precision, rate in wide_rate.items():
        print(f"| {precision} | {1e3 / rate:.1f} | {wide_rate['float32'] / rate:.2f}x |")


if __name__ == "__main__":
    main()
