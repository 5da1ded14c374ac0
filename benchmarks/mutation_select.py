"""Skip cosmic-ray work items that say nothing about the maths (see benchmarks/mutation.toml).

Skipped: bitwise, shift, modulo, floor-division, invert and `not x` operators (on float tensors they
raise at once: trivially killed), and everything outside the functions named in SELECTED (the update, Adam, the
environment step; not checkpoints or logging). `--killed-in OLD.sqlite` also skips what an
earlier session killed (for a second pass with more tests).
"""

import argparse
import ast
import re
from pathlib import Path

from cosmic_ray.work_db import WorkDB, use_db
from cosmic_ray.work_item import TestOutcome, WorkerOutcome, WorkResult

TRIVIAL = re.compile(r"(BitOr|BitAnd|BitXor|LShift|RShift|_Mod|Mod_|FloorDiv|Invert|USub_Not)")
SELECTED = {  # module -> the functions or classes (qualified names) to mutate; None: the whole file
    "bsn/training/losses.py": None,
    "bsn/policy/critics.py": None,
    "bsn/policy/actor.py": None,
    "bsn/training/update.py": ["actor_critic_update", "update_targets", "EagerOptimizers", "FunctionalOptimizers"],
    "bsn/training/adam.py": ["adam_", "fused_adam_"],
    "bsn/training/agent.py": ["BSACAgent.__init__", "BSACAgent.alpha", "BSACAgent.update"],
    "bsn/training/trainer.py": ["Trainer._env_step", "Trainer._learning"],
}


def line_ranges(module: str, names: list[str] | None) -> list[tuple[int, int]] | None:
    """The inclusive line ranges of `names` in `module`, found by parsing it (so edits elsewhere in
    the file do not shift them)."""
    if names is None:
        return None
    found = {}

    def visit(node, prefix=""):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.ClassDef)):
                name = prefix + child.name
                found[name] = (child.lineno, child.end_lineno)
                visit(child, name + ".")

    visit(ast.parse(Path(module).read_text()))
    missing = [n for n in names if n not in found]
    if missing:
        raise SystemExit(f"{module}: no {', '.join(missing)} (update SELECTED in {__file__})")
    return [found[n] for n in names]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("session")
    ap.add_argument("--killed-in")
    args = ap.parse_args()

    def key(item):
        return tuple((str(m.module_path), m.operator_name, m.occurrence) for m in item.mutations)

    done = set()
    if args.killed_in:
        with use_db(args.killed_in, WorkDB.Mode.open) as old:
            for item, result in old.completed_work_items:
                if result.worker_outcome == WorkerOutcome.SKIPPED or result.test_outcome in (
                    TestOutcome.KILLED,
                    TestOutcome.INCOMPETENT,
                ):
                    done.add(key(item))
    ranges_of = {module: line_ranges(module, names) for module, names in SELECTED.items()}
    kept = skipped = 0
    with use_db(args.session, WorkDB.Mode.open) as db:
        for item in list(db.pending_work_items):
            m = item.mutations[0]
            ranges = ranges_of.get(str(m.module_path), [])
            inside = ranges is None or any(a <= m.start_pos[0] <= b for a, b in ranges)
            if not inside or TRIVIAL.search(m.operator_name) or key(item) in done:
                db.set_result(item.job_id, WorkResult(output="skipped", worker_outcome=WorkerOutcome.SKIPPED))
                skipped += 1
            else:
                kept += 1
    print(f"{kept} mutants to run, {skipped} skipped")


if __name__ == "__main__":
    main()
