#!/usr/bin/env bash
# Seeded runs of BASE (a commit) and of the working tree must write the same metrics.csv and
# evaluations.csv (the wall-clock columns left out): the check a refactor that promises "the same
# arithmetic" runs, eager and compiled, SAC and CrossQ.
#
#   benchmarks/same_arithmetic.sh BASE [STEPS]      # e.g. benchmarks/same_arithmetic.sh 8b1ad3c 1200
#
# Uses .venv; BASE is checked out into a temporary git worktree. Takes a few minutes (the compiled
# runs compile once each).
set -euo pipefail
base=${1:?usage: same_arithmetic.sh BASE [STEPS]}
steps=${2:-1200}
root=$(cd "$(dirname "$0")/.." && pwd)
py="$root/.venv/bin/python"
work=$(mktemp -d)
trap 'git -C "$root" worktree remove --force "$work/base" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
git -C "$root" worktree add --detach "$work/base" "$base" >/dev/null
export TORCHINDUCTOR_CACHE_DIR=${TORCHINDUCTOR_CACHE_DIR:-/tmp/inductor_cache}

run() {  # tree label spec compile: bsn.train of that tree's package (the public API, the same in both)
  (cd "$1" && PYTHONPATH="$1" "$py" -c "import bsn, sys; assert bsn.__file__.startswith('$1'), bsn.__file__
bsn.train('$3', steps=$steps, seed=3, threads=1, run_dir='$work/$2', eval_every=400, eval_episodes=2,
          overrides=['train.compile=$4', 'train.log_every=100'], progress=False, log=lambda *_: None)")
}
strip_time() {  # the CSV without its time/* columns
  "$py" - "$1" <<'EOF'
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
keep = [i for i, name in enumerate(rows[0]) if not name.startswith("time/")]
for row in rows:
    print(",".join(row[i] for i in keep))
EOF
}
status=0
for case in "specs/hopper_3p.yaml false" "specs/hopper_3p.yaml true" "specs/crossq/hopper_1p_crossq.yaml false" \
  "specs/crossq/hopper_1p_crossq.yaml true"; do
  set -- $case
  name=$(basename "$1" .yaml)-compile-$2
  run "$work/base" "base-$name" "$1" "$2"
  run "$root" "head-$name" "$1" "$2"
  for f in metrics.csv evaluations.csv; do
    if diff <(strip_time "$work/base-$name/$f") <(strip_time "$work/head-$name/$f") >/dev/null; then
      echo "same      $name $f ($(wc -l <"$work/head-$name/$f") lines)"
    else
      echo "DIFFERENT $name $f"; status=1
    fi
  done
done
exit $status
