"""CrossQ against SAC (or any two labels) at equal wall-clock, from committed evaluations.

    python benchmarks/equal_cost.py --from docs/results --env Hopper-v5 --cost-ratio 1.19
    python benchmarks/equal_cost.py --from docs/results --env Humanoid-v5 --cheap sac --dear crossq --cost-ratio 1.24

--cost-ratio is the dearer label's seconds per environment step over the cheaper one's, measured in
one run on one CPU: the "crossq's cost per step vs SAC's" column of
`python benchmarks/bench_speed.py --part 5 --threads 1`. See bsn/study/equal_cost.py for how the
two are matched.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bsn.study import equal_cost, evaluations
from bsn.study.report import load_csv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--from", dest="folder", type=Path, default=Path("docs/results"))
    parser.add_argument("--env", required=True)
    parser.add_argument("--cheap", default="sac", help="the label whose steps cost less")
    parser.add_argument("--dear", default="crossq", help="the label whose steps cost more")
    parser.add_argument("--cost-ratio", type=float, required=True, help="dear's cost per step / cheap's")
    args = parser.parse_args()
    curves = load_csv(evaluations.csv_path(args.folder, args.env))
    try:
        print(equal_cost.table(curves, args.cheap, args.dear, args.cost_ratio))
    except ValueError as error:
        raise SystemExit(f"error: {error}") from None


if __name__ == "__main__":
    main()
