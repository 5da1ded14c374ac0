"""Skip cosmic-ray work items that say nothing about the maths (see benchmarks/mutation.toml).

Skipped: bitwise, shift, modulo, floor-division, invert and `not x` operators (on float tensors they
raise at once: trivially killed), and lines outside the update in agent.py (checkpoints, the fused Adam
wrapper) and outside the environment step in trainer.py. `--killed-in OLD.sqlite` also skips what an
earlier session killed (for a second pass with more tests).
"""

import argparse
import re

from cosmic_ray.work_db import WorkDB, use_db
from cosmic_ray.work_item import TestOutcome, WorkerOutcome, WorkResult

TRIVIAL = re.compile(r"(BitOr|BitAnd|BitXor|LShift|RShift|_Mod|Mod_|FloorDiv|Invert|USub_Not)")
RANGES = {  # module -> inclusive line ranges to mutate (None: the whole file)
    "bsn/training/losses.py": None,
    "bsn/policy/critics.py": None,
    "bsn/policy/actor.py": None,
    # line numbers as of commit a470297: update them when these files change
    "bsn/training/agent.py": [(108, 243)],  # BSACAgent.__init__ to the end of update()
    "bsn/training/trainer.py": [(162, 187)],  # _env_step and _learning
}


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
    kept = skipped = 0
    with use_db(args.session, WorkDB.Mode.open) as db:
        for item in list(db.pending_work_items):
            m = item.mutations[0]
            ranges = RANGES.get(str(m.module_path), [])
            inside = ranges is None or any(a <= m.start_pos[0] <= b for a, b in ranges)
            if not inside or TRIVIAL.search(m.operator_name) or key(item) in done:
                db.set_result(item.job_id, WorkResult(output="skipped", worker_outcome=WorkerOutcome.SKIPPED))
                skipped += 1
            else:
                kept += 1
    print(f"{kept} mutants to run, {skipped} skipped")


if __name__ == "__main__":
    main()
