"""Run `bsn suggest` on every robot model available offline and print a table.

    scripts/fetch_robot_models.sh          # once: dm_control and mujoco_playground into third_party/
    python scripts/suggest_zoo.py          # Gymnasium's MJCFs + whatever third_party holds

For each model: the suggested spec (default options) is written to a temporary file,
loaded and resolved by the same code as `bsn validate`, and checked to cover every
actuator exactly once. Seconds are suggest + validate, wall clock.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import gymnasium

import bsn
from bsn.errors import RobotModelError, SpecError
from bsn.graph.suggest import SuggestError, suggest

ROOT = Path(__file__).resolve().parent.parent
THIRD = ROOT / "third_party"


def model_files() -> list[tuple[str, Path]]:
    gym_assets = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets"
    found = [("gymnasium", p) for p in sorted(gym_assets.glob("*.xml"))]
    for suite in sorted(THIRD.glob("dm_control-*/dm_control/suite")):
        found += [("dm_control", p) for p in sorted(suite.glob("*.xml"))]
    for loco in sorted(THIRD.glob("playground-*/mujoco_playground/_src/locomotion")):
        for robot_dir in sorted(p for p in loco.iterdir() if (p / "xmls").is_dir()):
            # One model per robot: the plain robot file if it compiles alone, else its flat-terrain scene.
            xmls = sorted((robot_dir / "xmls").glob("*.xml"))
            robots = [p for p in xmls if "mjx" in p.name and not p.name.startswith(("scene", "sensor"))]
            scenes = [p for p in xmls if p.name.startswith("scene") and "flat" in p.name] or [
                p for p in xmls if p.name.startswith("scene")
            ]
            found += [("playground", p) for p in (robots[:1] + scenes[:1])]
    return found


def check(path: Path) -> tuple[int, int, int, float, str]:
    start = time.perf_counter()
    text = suggest(mjcf=path)
    with tempfile.TemporaryDirectory() as tmp:
        spec_file = Path(tmp) / "suggested.yaml"
        spec_file.write_text(text)
        graph = bsn.resolve(bsn.load_spec(spec_file))
    seconds = time.perf_counter() - start
    covered = sorted(i for n in graph.nodes for i in n.action_indices)
    ok = covered == list(range(graph.action_dim)) and seconds < 5
    return graph.action_dim, len(graph), graph.depth, seconds, "ok" if ok else "FAIL"


def main() -> int:
    rows, failures = [], 0
    for origin, path in model_files():
        label = f"{origin}:{path.parent.parent.name + '/' if origin == 'playground' else ''}{path.name}"
        try:
            rows.append((label, *check(path)))
        except (RobotModelError, SpecError, SuggestError) as exc:
            reason = str(exc).splitlines()[0]
            rows.append((label, "-", "-", "-", "-", "skip: " + reason[-70:]))
            failures += "no actuators" not in reason and "not found in" not in reason
    print("| robot | actuators | nodes | depth | seconds | ok |")
    print("|---|---:|---:|---:|---:|---|")
    for label, nu, nodes, depth, secs, ok in rows:
        secs = f"{secs:.2f}" if isinstance(secs, float) else secs
        print(f"| {label} | {nu} | {nodes} | {depth} | {secs} | {ok} |")
    bad = sum(1 for r in rows if r[-1] == "FAIL") + failures
    print(f"\n{len(rows)} models, {sum(1 for r in rows if r[-1] == 'ok')} ok, {bad} failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
