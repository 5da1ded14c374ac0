"""The default job behind `bsn demo`: check the shipped specs and draw the paper's networks."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from bsn.draw import draw
from bsn.resolve import resolve
from bsn.spec import load_spec

SPECS_DIR = Path(__file__).resolve().parent.parent / "specs"
PAPER_SPECS = ("hopper_3p", "walker2d_5p", "humanoid_5p")


def run_demo(out_dir: Path, log: Callable[[str], None] = print, specs_dir: Path = SPECS_DIR) -> list[Path]:
    """Resolve every spec in `specs_dir`; draw the paper's three BSNs with their robots."""
    out_dir = Path(out_dir)
    if not specs_dir.is_dir():
        raise RuntimeError(f"{specs_dir}: no specs folder here; run from a bsn checkout or pass --specs-dir")
    written = []
    for path in sorted(specs_dir.glob("*.yaml")):
        graph = resolve(load_spec(path))
        log(f"ok {path.name}: {len(graph)} tactics, depth {graph.depth}")
        if path.stem in PAPER_SPECS:
            written.append(draw(graph, out_dir / f"{path.stem}.png", robot=True))
            log(f"   drew {written[-1]}")
    return written
