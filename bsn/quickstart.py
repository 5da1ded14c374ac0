"""The default job behind `bsn demo`: check the shipped specs, draw the paper's networks,
and train hopper_3p for a few minutes."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from bsn.errors import UsageError
from bsn.graph.draw import draw
from bsn.graph.resolve import resolve
from bsn.spec.models import load_spec

SPECS_DIR = Path(__file__).resolve().parent.parent / "specs"
PAPER_SPECS = ("hopper_3p", "walker2d_5p", "humanoid_5p")
# A short budget: about three minutes on two cores. Enough to see the curve rise, not to converge.
DEMO_TRAIN = {
    "total_steps": 12_000,
    "random_steps": 2_000,
    "learning_starts": 2_000,
    "eval_every": 2_000,
    "eval_episodes": 5,
    "checkpoint_every": 4_000,
}


def run_demo(
    out_dir: Path,
    log: Callable[[str], None] = print,
    specs_dir: Path = SPECS_DIR,
    train_steps: int | None = None,
    progress: bool = True,
) -> Path | None:
    """Resolve every spec in `specs_dir`, draw the paper's three BSNs, train hopper_3p.

    Returns the run directory (None when train_steps is 0)."""
    out_dir = Path(out_dir)
    if not specs_dir.is_dir():
        raise UsageError(f"{specs_dir}: no specs folder here; run from a bsn checkout or pass --specs-dir")
    for path in sorted(specs_dir.glob("*.yaml")):
        graph = resolve(load_spec(path))
        log(f"ok {path.name}: {len(graph)} tactics, depth {graph.depth}")
        if path.stem in PAPER_SPECS:
            log(f"   drew {draw(graph, out_dir / f'{path.stem}.png', robot=True)}")
    if train_steps == 0:
        return None
    from bsn.training.trainer import train

    settings = dict(DEMO_TRAIN, **({"total_steps": train_steps} if train_steps else {}))
    run_dir = out_dir / "hopper_3p_run"
    if run_dir.exists():
        import shutil

        shutil.rmtree(run_dir)  # the demo starts afresh each time; real runs never overwrite
    result = train(
        specs_dir / "hopper_3p.yaml", seed=0, run_dir=run_dir, overrides=settings, progress=progress, log=log
    )
    returns = ", ".join(f"{e['step']}: {e['mean']:.0f}" for e in result.evaluations)
    log(f"evaluation returns (step: mean of {settings['eval_episodes']} episodes): {returns}")
    log(f"learning curve: {run_dir / 'curve.png'}; metrics: {run_dir / 'metrics.csv'}")
    return run_dir
