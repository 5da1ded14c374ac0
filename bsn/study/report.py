"""Learning curves and return tables over seeds, from results.db or from the evaluations CSVs.

Curves: x = environment steps; per algorithm the mean over seeds and a 95% percentile
bootstrap confidence band (2,000 resamples of the seeds, fixed RNG seed). Tables: at
fixed budgets, the mean, the interquartile mean (IQM: mean of the middle 50% of seeds,
as in rliable) and the bootstrap CI of the mean; and the same statistics of each seed's
average over its evaluations in the last 20% of the common budget, which one unlucky
evaluation moves far less than a single point. A second table sets every algorithm against
a reference (bsn's SAC-1P, labelled `sac`, unless told otherwise): the difference of means
and the probability of improvement, each with its bootstrap CI (bsn.study.stats). The same figures
and tables are drawn of the forward distance per evaluation episode where an ENV_forward.csv has it
(`forward_curves`: a walk return cannot tell standing from walking).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bsn.study import evaluations, forward
from bsn.study.evaluations import Evaluation
from bsn.study.results import ResultsDB
from bsn.study.stats import bootstrap_ci, compare, iqm

TABLE_STEPS = (100_000, 300_000, 1_000_000)
LATE_FRACTION = 0.2  # the "last 20%" column averages evaluations after 80% of the budget
REFERENCE = "sac"  # bsn's SAC-1P in the studies of docs/results.md


@dataclass
class Curves:
    env: str
    steps: dict[str, np.ndarray]  # algo -> eval steps common to all its seeds
    returns: dict[str, np.ndarray]  # algo -> [seeds, steps] mean evaluation returns (or `quantity`)
    quantity: str = "evaluation return"  # what `returns` holds (the figures' y label)
    unit: str = ""  # of `quantity`, beside it in the figures and tables
    decimals: int = 0  # in the tables

    def label(self) -> str:
        return f"{self.quantity} ({self.unit})" if self.unit else self.quantity


def forward_curves(path: str | Path) -> Curves:
    """Curves of the mean forward distance per evaluation from an ENV_forward.csv, as env
    "ENV_forward" (so its figures and tables are ENV_forward.png, ENV_forward.md)."""
    rows = forward.read(path)
    if not rows:
        raise evaluations.EvaluationsError(f"{path}: no forward distances in it (only a header)")
    env = Path(path).name.removesuffix(forward.SUFFIX)
    curves = curves_of(f"{env}_forward", rows)
    return replace(curves, quantity="forward distance per episode", unit="m", decimals=1)


def curves_of(env: str, rows: Iterable[Evaluation] | Iterable[forward.ForwardRow]) -> Curves:
    """Curves from evaluation rows (or forward rows: any with algo, seed, step and mean): per algorithm,
    the steps every one of its seeds evaluated."""
    per_algo: dict[str, dict[int, dict[int, float]]] = {}
    for row in rows:
        per_algo.setdefault(row.algo, {}).setdefault(row.seed, {})[row.step] = row.mean
    steps, returns = {}, {}
    for algo, seeds in per_algo.items():
        runs = [seeds[s] for s in sorted(seeds)]
        common = sorted(set.intersection(*(set(r) for r in runs)))
        steps[algo] = np.array(common, dtype=int)
        returns[algo] = np.array([[r[s] for s in common] for r in runs], dtype=float).reshape(len(runs), len(common))
    return Curves(env, steps, returns)


def load_curves(db: ResultsDB, env: str, include_unfinished: bool = True) -> Curves:
    return curves_of(env, evaluations.from_db(db, env, include_unfinished))


def load_csv(path: str | Path) -> Curves:
    """Curves from an ENV_evaluations.csv alone (no results.db); a file without rows is an error."""
    rows = evaluations.read(path)
    if not rows:
        raise evaluations.EvaluationsError(f"{path}: no evaluations in it (only a header)")
    return curves_of(evaluations.env_of(path), rows)


def plot(curves: Curves, out_stem: Path, title: str | None = None, reference: str | None = None) -> list[Path]:
    """The band figure (ENV.png/.svg): each algorithm's mean over seeds and a 95% bootstrap band;
    `reference`, where given, in black."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=120)
    for algo in sorted(curves.steps):
        x, y = curves.steps[algo], curves.returns[algo]
        if not len(x):
            continue
        low, high = bootstrap_ci(y)
        color = {"color": "black"} if algo == reference else {}
        (line,) = ax.plot(x, y.mean(0), label=f"{algo} (n={y.shape[0]})", **color)
        ax.fill_between(x, low, high, alpha=0.2 if algo != reference else 0.12, color=line.get_color())
    ax.set_xlabel("environment steps")
    ax.set_ylabel(f"{curves.label()}, deterministic")
    ax.set_title(title or f"{curves.env}: mean and 95% bootstrap CI over seeds")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    written = []
    for ext in ("png", "svg"):
        path = Path(f"{out_stem}.{ext}")
        path.parent.mkdir(parents=True, exist_ok=True)
        # no date and fixed element ids: the same data redraws to the same file, which lives in git
        with matplotlib.rc_context({"svg.hashsalt": "bsn"}):
            fig.savefig(path, metadata={"Date": None} if ext == "svg" else None)
        written.append(path)
    plt.close(fig)
    return written


def plot_seeds(curves: Curves, out_stem: Path) -> Path:
    """One panel per algorithm with every seed's curve and their mean: what a band over three
    seeds hides (a seed stuck on a plateau, single evaluations that swing by hundreds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    algos = [a for a in sorted(curves.steps) if len(curves.steps[a])]
    cols = min(3, len(algos))
    rows = -(-len(algos) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.6 * rows), dpi=110, sharex=True, sharey=True)
    axes = np.atleast_1d(axes).ravel()
    for ax, algo in zip(axes, algos, strict=False):
        x, y = curves.steps[algo], curves.returns[algo]
        for seed_curve in y:
            ax.plot(x, seed_curve, lw=0.9, alpha=0.7)
        ax.plot(x, y.mean(0), color="black", lw=1.8)  # the mean
        ax.set_title(f"{algo} ({y.shape[0]} seeds)", fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[len(algos) :]:
        ax.axis("off")
    for ax in axes[(rows - 1) * cols :]:
        ax.set_xlabel("environment steps")
    for ax in axes[::cols]:
        ax.set_ylabel(curves.label(), fontsize=8)
    fig.suptitle(f"{curves.env}: every seed", fontsize=10)
    fig.tight_layout()
    path = Path(f"{out_stem}_seeds.png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def at_or_before(steps: np.ndarray, budget: float) -> int | None:
    """Index of the last evaluation at or before `budget`."""
    where = np.nonzero(steps <= budget)[0]
    return int(where[-1]) if len(where) else None


def _final(curves: Curves) -> tuple[int, int]:
    """The last step every algorithm reached, and where its "last 20%" begins."""
    finals = [int(s[-1]) for s in curves.steps.values() if len(s)]
    final = min(finals) if finals else 0
    return final, int((1 - LATE_FRACTION) * final)


def _late(steps: np.ndarray, returns: np.ndarray, late_from: int, final: int) -> np.ndarray | None:
    """Each seed's average over its evaluations in (late_from, final]."""
    late = (steps > late_from) & (steps <= final)
    return returns[:, late].mean(1) if late.any() else None


def table(curves: Curves, budgets: tuple[int, ...] = TABLE_STEPS) -> str:
    """Markdown table of returns at the fixed budgets every algorithm reached, and at the final common step."""
    final, late_from = _final(curves)
    columns = [b for b in budgets if b <= final] + ([final] if final and final not in budgets else [])
    headers = [f"{b:,} steps: mean [95% CI] (IQM)" for b in columns]
    if final:
        headers.append(f"average of evaluations in ({late_from:,}, {final:,}]: mean [95% CI] (IQM)")
    name = f"{curves.env} ({curves.unit})" if curves.unit else curves.env
    lines = [f"| {name} | seeds | " + " | ".join(headers) + " |", "|---|---:|" + "---:|" * len(headers)]
    for algo in sorted(curves.steps):
        steps, returns = curves.steps[algo], curves.returns[algo]
        per_seed = [returns[:, i] if (i := at_or_before(steps, b)) is not None else None for b in columns]
        if final:
            per_seed.append(_late(steps, returns, late_from, final))
        cells = ["-" if vals is None else _summary(vals, curves.decimals) for vals in per_seed]
        lines.append(f"| {algo} | {returns.shape[0]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _summary(per_seed: np.ndarray, decimals: int = 0) -> str:
    low, high = bootstrap_ci(per_seed[:, None])
    d = decimals
    return f"{per_seed.mean():.{d}f} [{float(low[0]):.{d}f}, {float(high[0]):.{d}f}] ({iqm(per_seed):.{d}f})"


def comparison_table(curves: Curves, reference: str = REFERENCE, rows: list[str] | None = None) -> str:
    """Markdown table of every other algorithm (or of `rows`) against `reference` at the final common
    step and over the last 20%: difference of means and probability of improvement (P(X > Y) over pairs
    of seeds, ties 1/2), each with a 95% bootstrap CI over the seeds of both. Empty when `reference`
    has no evaluations here or is alone."""
    wanted = sorted(curves.steps) if rows is None else rows
    others = [a for a in wanted if a != reference and a in curves.steps and len(curves.steps[a])]
    if reference not in curves.steps or not len(curves.steps[reference]) or not others:
        return ""
    # the last step the compared rows all reached: a run of another row that stopped early does not cut it
    final, late_from = _final(replace(curves, steps={a: curves.steps[a] for a in [reference, *others]}))
    if not final:
        return ""

    def values(algo: str) -> tuple[np.ndarray | None, np.ndarray | None]:
        steps, returns = curves.steps[algo], curves.returns[algo]
        i = at_or_before(steps, final)
        return (returns[:, i] if i is not None else None), _late(steps, returns, late_from, final)

    headers = []
    for where in (f"{final:,} steps", f"average of ({late_from:,}, {final:,}]"):
        headers += [f"{where}: mean - {reference} [95% CI]", f"{where}: P(better than {reference}) [95% CI]"]
    ref = values(reference)
    ref_seeds = curves.returns[reference].shape[0]
    lines = [
        f"| {curves.env}{f' ({curves.unit})' if curves.unit else ''} against {reference} ({ref_seeds} seeds) | seeds | "
        + " | ".join(headers)
        + " |",
        "|---|---:|" + "---:|" * len(headers),
    ]
    for algo in others:
        cells = []
        for x, y in zip(values(algo), ref, strict=True):
            if x is None or y is None:
                cells += ["-", "-"]
                continue
            c = compare(x, y)
            (dl, dh), (pl, ph) = c.difference_ci, c.improvement_ci
            d = curves.decimals
            cells += [f"{c.difference:+.{d}f} [{dl:+.{d}f}, {dh:+.{d}f}]", f"{c.improvement:.2f} [{pl:.2f}, {ph:.2f}]"]
        lines.append(f"| {algo} | {curves.returns[algo].shape[0]} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(
        f"P(better than {reference}): the chance that a seed of the row beats a seed of {reference} "
        "(ties count 1/2; rliable's probability of improvement). CIs: 2,000 bootstrap resamples "
        "of each algorithm's seeds, drawn independently."
    )
    return "\n".join(lines) + "\n"


def parse_reference(text: str) -> tuple[str, list[str] | None]:
    """ "sac" -> every algorithm against sac; "sac-paper=bsac-paper,sac-paper-alpha3" -> those two."""
    reference, _, rows = text.partition("=")
    return reference.strip(), ([r.strip() for r in rows.split(",") if r.strip()] if rows else None)


def runs_table(env: str, records: Iterable[evaluations.RunRecord]) -> str:
    """What ran, per algorithm and budget: seeds finished and not, machine hours, CPUs, commits."""
    groups: dict[tuple[str, int], list[evaluations.RunRecord]] = {}
    for record in records:
        groups.setdefault((record.algo, record.steps), []).append(record)
    if not groups:
        return ""
    lines = [
        f"| {env}: what ran | steps | seeds finished | not finished | hours (all seeds) | CPU | commits |",
        "|---|---:|---|---|---:|---|---|",
    ]
    for (algo, steps), runs in sorted(groups.items()):
        done = [str(r.seed) for r in runs if r.status == "finished"]
        other = [f"{r.seed} ({r.status})" for r in runs if r.status != "finished"]
        cpus = ", ".join(sorted({cpu for r in runs for cpu in r.cpu.split(evaluations.SEGMENT_SEPARATORS["cpu"])}))
        commits = ", ".join(sorted({c for r in runs for c in r.commit.split(evaluations.SEGMENT_SEPARATORS["commit"])}))
        hours = sum(r.wall_h for r in runs)
        lines.append(
            f"| {algo} | {steps:,} | {' '.join(done) or '-'} | {', '.join(other) or '-'} | {hours:.1f} | {cpus} "
            f"| {commits} |"
        )
    return "\n".join(lines) + "\n"


def report(curves: Curves, reference: str | list[str] = REFERENCE, runs: Iterable[evaluations.RunRecord] = ()) -> str:
    """The markdown file `bsn plot` writes per env: the returns table, one comparison per reference
    (each "LABEL" or "LABEL=ROW,ROW", see `parse_reference`), then what ran (`runs_table`)."""
    parts = [table(curves)]
    for text in [reference] if isinstance(reference, str) else reference:
        comparison = comparison_table(curves, *parse_reference(text))
        if comparison:
            parts.append(comparison)
    ran = runs_table(curves.env, runs)
    if ran:
        parts.append(ran)
    return "\n".join(parts)


def draw(
    curves: Curves,
    out_dir: Path,
    reference: str | list[str] = REFERENCE,
    runs: Iterable[evaluations.RunRecord] = (),
) -> tuple[list[Path], str]:
    """Every figure and table of one env into `out_dir`: ENV.png/.svg (band), ENV_seeds.png and
    ENV.md (`report`); for each reference that names its rows (REF=A,B), ENV_vs_REF.png/.svg with
    only those curves (seven bands in one figure cannot be told apart). Returns the files written
    and the markdown."""
    out_dir = Path(out_dir)
    stem = out_dir / curves.env
    written = [*plot(curves, stem), plot_seeds(curves, stem)]
    for label, rows in map(parse_reference, [reference] if isinstance(reference, str) else reference):
        if rows and label in curves.steps and (present := [a for a in [label, *rows] if a in curves.steps]):
            group = replace(
                curves, steps={a: curves.steps[a] for a in present}, returns={a: curves.returns[a] for a in present}
            )
            title = f"{curves.env}: against {label} (black); mean, 95% bootstrap CI"
            written += plot(group, out_dir / f"{curves.env}_vs_{label}", title, reference=label)
    text = report(curves, reference, runs)
    md = out_dir / f"{curves.env}.md"
    md.write_text(text)
    return [*written, md], text
