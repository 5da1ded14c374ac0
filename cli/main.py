"""`bsn` commands. Each one parses options, calls the library, and turns known errors
into a clear message and a non-zero exit code."""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

import bsn
from bsn.errors import SpecError
from bsn.training.signals import stop_on_sigterm

app = typer.Typer(
    help="Bayesian Strategy Networks: declarative structured policies for robots.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
out = Console(highlight=False)
err = Console(stderr=True, highlight=False)


def _fail(message: str) -> typer.Exit:
    from rich.markup import escape

    err.print(f"[red]error:[/red] {escape(message)}", markup=True, soft_wrap=True)  # messages hold [brackets]
    return typer.Exit(1)


def _print_problems(exc: SpecError) -> None:
    for problem in exc.problems:
        err.print(str(problem), markup=False, soft_wrap=True)


@contextmanager
def _user_errors():
    """A SpecError prints its FILE:LINE:COL problems, any other bsn error (BsnError) or an OSError (a
    file that cannot be read or written) its message; both exit 1. Python's own exceptions (bugs)
    are not caught here: they keep their traceback."""
    from bsn.errors import BsnError

    try:
        yield
    except SpecError as exc:
        _print_problems(exc)
        raise typer.Exit(1) from None
    except (BsnError, OSError) as exc:
        raise _fail(str(exc)) from None


def _print_or_write(text: str, output: Path | None) -> None:
    """`text` to stdout, or into the file `output`."""
    if output is None:
        typer.echo(text, nl=False)
        return
    try:
        output.write_text(text)
    except OSError as exc:
        raise _fail(f"cannot write {output}: {exc.strerror}") from None


def _headless_gl() -> None:
    """Offscreen rendering through EGL unless the user chose a GL; must precede MuJoCo's GL import."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")


def _one_line_warnings() -> None:
    """Warnings as one line, 'warning: message', without the Python source line Python adds."""
    import warnings

    warnings.formatwarning = lambda message, category, *args, **kwargs: f"warning: {message}\n"


_one_line_warnings()


@app.command()
def validate(
    specs: Annotated[list[Path], typer.Argument(help="Spec files to check.")],
) -> None:
    """Check specs against their real robot models; report every problem as FILE:LINE:COL."""
    failed = 0
    for path in specs:
        try:
            graph = bsn.resolve(bsn.load_spec(path))
        except SpecError as exc:
            _print_problems(exc)
            failed += 1
            continue
        out.print(f"[green]ok[/green] {path}: {graph.summary()}", soft_wrap=True)
    if failed:
        err.print(f"{failed} of {len(specs)} spec(s) have problems")
        raise typer.Exit(1)


@app.command()
def draw(
    spec: Annotated[Path, typer.Argument(help="Spec file.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Output file: .svg, .png, .pdf or .dot.")],
    robot: Annotated[bool, typer.Option("--robot", help="Draw the robot's kinematic tree beside the network.")] = False,
    render: Annotated[
        bool, typer.Option("--render", help="PNG: a MuJoCo still of the robot, coloured by tactic, beside the network.")
    ] = False,
) -> None:
    """Draw the strategy network (and optionally the robot) with Graphviz."""
    from bsn.graph.draw import draw as draw_graph

    if render:
        _headless_gl()
        from bsn.runs.video import draw_with_render, scene_for

        if output.suffix.lower() != ".png":
            raise _fail("--render writes a .png")
        with _user_errors():
            loaded = bsn.load_spec(spec)
            model, pose = scene_for(loaded)
            written = draw_with_render(bsn.resolve(loaded), model, output, qpos=pose)
        out.print(f"wrote {written}")
        return
    with _user_errors():
        graph = bsn.resolve(bsn.load_spec(spec))
        written = draw_graph(graph, output, robot=robot)
    out.print(f"wrote {written}")


@app.command()
def suggest(
    source: Annotated[str, typer.Argument(help="A Gymnasium env id, an MJCF (.xml) path or a URDF (.urdf) path.")],
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Write the spec here instead of stdout.")
    ] = None,
    per: Annotated[str, typer.Option(help="Granularity: actuator, body or limb.")] = "body",
    roots: Annotated[str, typer.Option(help="Root-level groups: attach (to the hub), merge or separate.")] = "attach",
    nodes: Annotated[int | None, typer.Option(help="Merge groups along the tree until this many remain.")] = None,
    structure: Annotated[str, typer.Option(help="tree (morphology), chain or star.")] = "tree",
    name: Annotated[str | None, typer.Option(help="Spec name (default: from the robot).")] = None,
    env: Annotated[
        str | None, typer.Option(help="Wrap the MJCF in this Gymnasium env (xml_file) for training.")
    ] = None,
    task: Annotated[
        str | None,
        typer.Option(help="walk or reach: bsn builds the training environment from the MJCF or URDF (robot.task)."),
    ] = None,
) -> None:
    """Suggest a spec from a robot's kinematic tree (see the README for the rules)."""
    from bsn.errors import RobotModelError
    from bsn.graph.suggest import SuggestError
    from bsn.graph.suggest import suggest as suggest_spec

    path = Path(source)
    kind = {".xml": "mjcf", ".urdf": "urdf"}.get(path.suffix.lower())
    if kind is None and path.exists():
        raise _fail(f"{source}: unknown robot file type; use .xml (MJCF) or .urdf")
    try:
        text = suggest_spec(
            **({kind: path} if kind else {"env": source}),
            per=per,
            roots=roots,
            nodes=nodes,
            structure=structure,
            name=name,
            relative_to=(output.resolve().parent if output else None),
            wrap_env=env,
            task=task,
        )
    except (RobotModelError, SuggestError) as exc:
        raise _fail(str(exc)) from None
    _print_or_write(text, output)
    if output is not None:
        err.print(f"wrote {output}")


@app.command()
def schema(
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Write to a file instead of stdout.")] = None,
) -> None:
    """Print the JSON Schema of the spec language (for editors)."""
    text = json.dumps(bsn.spec.models.json_schema(), indent=2) + "\n"
    _print_or_write(text, output)


@app.command()
def train(
    spec: Annotated[Path | None, typer.Argument(help="Spec file (omit with --resume).")] = None,
    steps: Annotated[
        int | None, typer.Option(min=1, help="Environment steps (default: the spec's train.total_steps).")
    ] = None,
    seed: Annotated[int, typer.Option(min=0, help="Seed for networks, env, replay sampling and evaluation.")] = 0,
    run_dir: Annotated[Path | None, typer.Option(help="Run directory (default: runs/NAME/seedS-TIME).")] = None,
    threads: Annotated[
        int | None,
        typer.Option(
            min=1, help="torch threads (default: the cores other processes leave free; a resumed run keeps its own)."
        ),
    ] = None,
    eval_every: Annotated[int | None, typer.Option(min=1, help="Environment steps between evaluations.")] = None,
    eval_episodes: Annotated[int | None, typer.Option(min=1, help="Deterministic episodes per evaluation.")] = None,
    checkpoint_every: Annotated[int | None, typer.Option(min=1, help="Environment steps between checkpoints.")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="Override a train field: train.KEY=VALUE.")] = None,
    resume: Annotated[Path | None, typer.Option(help="Continue the run in this directory.")] = None,
    device: Annotated[
        str | None, typer.Option(help="auto, cpu or cuda (default: the spec's train.device, auto).")
    ] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """Train a spec with its algorithm (CrossQ unless it names SAC), or continue a run with --resume."""
    from bsn.training.trainer import resume as resume_run
    from bsn.training.trainer import train as train_run

    with (
        stop_on_sigterm() as stop_received,
        _user_errors(),
    ):
        should_stop = lambda: bool(stop_received)  # noqa: E731 - a lost KeyboardInterrupt still stops the run
        if resume is not None:
            if spec is not None or set_:
                raise _fail("--resume continues a run with its recorded spec; do not pass a spec or --set")
            if threads is not None:
                raise _fail("--resume continues a run with its recorded torch threads; do not pass --threads")
            result = resume_run(
                resume, steps=steps, device=device, progress=progress, log=out.print, should_stop=should_stop
            )
        elif spec is None:
            raise _fail("give a spec file, or --resume RUN_DIR")
        else:
            result = train_run(
                spec,
                steps=steps,
                seed=seed,
                run_dir=run_dir,
                threads=threads,
                eval_every=eval_every,
                eval_episodes=eval_episodes,
                checkpoint_every=checkpoint_every,
                overrides=set_ or None,
                device=device,
                progress=progress,
                log=out.print,
                should_stop=should_stop,
            )
    last = result.final_return
    summary = f"{result.status} at step {result.step}" + (
        f", last evaluation return {last:.1f}" if last is not None else ""
    )
    out.print(f"{summary}\nrun directory: {result.run_dir}", soft_wrap=True)  # paths whole, to copy
    if result.status == "interrupted":
        out.print(f"continue with: bsn train --resume {result.run_dir}", soft_wrap=True)
        raise typer.Exit(130)


@app.command()
def codegen(
    spec: Annotated[Path, typer.Argument(help="Spec file.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Where to write the actor module (.py).")],
    obs_dim: Annotated[
        int | None, typer.Option(min=1, help="Observation size (default: read from the spec's env).")
    ] = None,
) -> None:
    """Write a standalone PyTorch actor for a spec (imports torch only; loads bsn checkpoints)."""
    from bsn.errors import RobotModelError
    from bsn.runs.codegen import generate
    from bsn.training.envs import EnvError, observation_size

    try:
        loaded = bsn.load_spec(spec)
        graph = bsn.resolve(loaded)
        if obs_dim is None:
            obs_dim = observation_size(loaded)
        output.write_text(generate(loaded, graph, obs_dim))
    except SpecError as exc:
        _print_problems(exc)
        raise typer.Exit(1) from None
    except (EnvError, RobotModelError, OSError) as exc:
        raise _fail(f"{exc} (pass --obs-dim for a robot without an env)") from None
    out.print(f"wrote {output}")


@app.command()
def export(
    run_dir: Annotated[Path, typer.Argument(help="A training run directory.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Output file.")],
    format: Annotated[str, typer.Option("--format", help="onnx, or pt2 (torch.export).")] = "onnx",
) -> None:
    """Export the deterministic policy of a run's newest checkpoint: observation in, env-unit action out."""
    from bsn.runs.export import export_policy
    from bsn.runs.inference import load_policy

    with _user_errors():
        written = export_policy(load_policy(run_dir), format, output)
    out.print(f"wrote {written}")


@app.command(name="eval")
def evaluate_run(
    run_dir: Annotated[Path, typer.Argument(help="A training run directory.")],
    episodes: Annotated[int, typer.Option(min=1, help="Deterministic evaluation episodes.")] = 10,
    seed: Annotated[int, typer.Option(min=0, help="Episode k is reset with seed SEED + k.")] = 0,
    video: Annotated[Path | None, typer.Option(help="Also render one episode to this .mp4 or .gif.")] = None,
    color_tactics: Annotated[bool, typer.Option(help="Colour each body by the tactic that drives it.")] = False,
    device: Annotated[str, typer.Option(help="auto, cpu or cuda: where the policy runs.")] = "cpu",
) -> None:
    """Mean, std and every return of a run's deterministic policy over seeded episodes."""
    _headless_gl()  # before anything below imports MuJoCo's renderer
    import numpy as np

    from bsn.extras import MissingExtra
    from bsn.runs.inference import RunError, evaluate_run
    from bsn.runs.video import RenderError
    from bsn.training.envs import EnvError
    from bsn.training.runtime import DeviceError

    try:
        result = evaluate_run(run_dir, episodes, seed, device, video, color_tactics)
    except RenderError as exc:
        raise _fail(f"no video: {exc}") from None
    except (RunError, EnvError, DeviceError, MissingExtra, OSError) as exc:
        raise _fail(str(exc)) from None
    returns = result.returns
    out.print(
        f"{result.name} at step {result.step}: mean {np.mean(returns):.1f}, std {np.std(returns):.1f} "
        f"over {episodes} episodes (seeds {seed}..{seed + episodes - 1})"
    )
    out.print("returns: " + ", ".join(f"{r:.1f}" for r in returns))
    if result.video is not None:
        out.print(f"wrote {result.video} (episode seed {seed}, return {result.video_return:.1f})")


@app.command()
def compare(
    env: Annotated[str, typer.Option(help="Gymnasium env id, e.g. Hopper-v5.")],
    algos: Annotated[
        str, typer.Option(help="LABEL:SPEC.yaml for bsn, sb3-sac/td3/ddpg/ppo for baselines, comma-separated.")
    ],
    seeds: Annotated[int, typer.Option(min=1, help="Seeds 0..N-1.")] = 3,
    steps: Annotated[int, typer.Option(min=1, help="Environment steps per run.")] = 100_000,
    eval_every: Annotated[int, typer.Option(min=1, help="Environment steps between evaluations.")] = 5_000,
    eval_episodes: Annotated[int, typer.Option(min=1, help="Deterministic episodes per evaluation.")] = 10,
    workspace: Annotated[Path, typer.Option(help="Holds results.db and the run directories.")] = Path("workspace"),
    workers: Annotated[
        int, typer.Option(min=1, help="Parallel local processes (torch threads are split among them).")
    ] = 1,
    threads: Annotated[
        int | None,
        typer.Option(
            min=1,
            help="torch threads per run (default: the cores other processes leave free, split among the workers; "
            "with --ray also each task's CPUs).",
        ),
    ] = None,
    ray: Annotated[bool, typer.Option("--ray", help="Run the jobs as Ray tasks.")] = False,
    ray_address: Annotated[
        str | None, typer.Option(help="Ray cluster address (default: start a local instance).")
    ] = None,
    progress_every: Annotated[
        float, typer.Option(help="Seconds between lines on how far the runs under way are (0: none).")
    ] = 300.0,
    precision: Annotated[
        str, typer.Option(help="train.precision of every bsn run (one for all, so machines do not confound it).")
    ] = "float32",
    device: Annotated[
        str, typer.Option(help="auto, cpu or cuda for the bsn runs (SB3 runs stay on the CPU).")
    ] = "auto",
    committed: Annotated[
        Path | None,
        typer.Option(help="Folder of `bsn results export` CSVs: runs finished there with the same spec are not rerun."),
    ] = None,
) -> None:
    """Run bsn specs and SB3 baselines on the same env, budget, seeds and evaluation protocol."""
    from bsn.study.compare import compare as run_compare
    from bsn.study.compare import parse_algos, set_stop_requested

    try:
        stop = dict(on_first=lambda: set_stop_requested(True), on_exit=lambda: set_stop_requested(False))
        with stop_on_sigterm(**stop), _user_errors():
            outcomes = run_compare(
                env,
                parse_algos(algos),
                list(range(seeds)),
                steps,
                eval_every=eval_every,
                eval_episodes=eval_episodes,
                workspace=workspace,
                workers=workers,
                threads=threads,
                use_ray=ray or ray_address is not None,
                ray_address=ray_address,
                progress_every=progress_every,
                precision=precision,
                device=device,
                committed=committed,
                log=out.print,
            )
    except KeyboardInterrupt:
        err.print(
            f"interrupted: the runs under way saved checkpoints; rerun the same command to resume ({workspace})",
            soft_wrap=True,
            markup=False,
        )
        raise typer.Exit(130) from None
    failed = [o for o in outcomes if o["status"] == "failed"]
    for o in failed:
        err.print(f"failed: {o['key']}: {o.get('message', '')}", markup=False)
    out.print(f"done; see `bsn runs --workspace {workspace}` and `bsn plot --workspace {workspace}`")
    if failed:
        raise typer.Exit(1)


@app.command()
def runs(
    workspace: Annotated[Path, typer.Option(help="Workspace with results.db.")] = Path("workspace"),
    env: Annotated[str | None, typer.Option(help="Only this env.")] = None,
    algo: Annotated[str | None, typer.Option(help="Only this algorithm label.")] = None,
    status: Annotated[str | None, typer.Option(help="Only this status (finished, running, failed, ...).")] = None,
) -> None:
    """List the runs in a workspace's results store."""
    from rich.table import Table

    from bsn.study.results import ResultsDB

    with _user_errors():
        db = ResultsDB.open_existing(workspace)
    table = Table("env", "algo", "seed", "steps", "status", "evals", "last step", "last return", "wall (min)")
    for run in db.runs(env=env, algo=algo, status=status):
        evals = db.evals(run["id"])
        last = evals[-1] if evals else None
        table.add_row(
            run["env"],
            run["algo"],
            str(run["seed"]),
            str(run["steps"]),
            run["status"],
            str(len(evals)),
            str(last["step"]) if last else "-",
            f"{last['mean']:.1f}" if last else "-",
            f"{run['wall_s'] / 60:.1f}" if run["wall_s"] else "-",
        )
    out.print(table)


results_app = typer.Typer(help="A study's evaluations as CSV files to keep in git.", no_args_is_help=True)
app.add_typer(results_app, name="results")


@results_app.command("export")
def results_export(
    run_dirs: Annotated[
        list[Path] | None,
        typer.Argument(
            help="`bsn train` run directories to export instead of a workspace (needs --env); LABEL=RUN_DIR "
            "exports one under LABEL instead of its spec's name (needed for a run trained with --set).",
            metavar="RUN_DIRS",
        ),
    ] = None,
    workspace: Annotated[Path, typer.Option(help="Workspace with results.db.")] = Path("workspace"),
    out_dir: Annotated[Path, typer.Option("--out", help="Folder of the ENV_evaluations.csv files.")] = Path(
        "docs/results"
    ),
    env: Annotated[list[str] | None, typer.Option(help="Envs to export (default: all in the store).")] = None,
    finished_only: Annotated[bool, typer.Option(help="Leave out runs still running or interrupted.")] = False,
) -> None:
    """Write every evaluation of a workspace to OUT/ENV_evaluations.csv, one row per (algo, seed, step);
    rows already in the file that the workspace no longer has are kept. With RUN_DIRS: their
    evaluations (algo = each spec's name, or LABEL for LABEL=RUN_DIR) into OUT/ENV_evaluations.csv for the one --env given, and where
    they measured it each episode's forward distance into OUT/ENV_forward.csv."""
    from bsn.study import diagnostics as tactic_diagnostics
    from bsn.study import forward
    from bsn.study.evaluations import export, export_runs, from_run_dirs
    from bsn.study.results import ResultsDB

    if run_dirs:
        if not env or len(env) != 1:
            raise _fail("exporting run directories needs one --env NAME (the file is OUT/NAME_evaluations.csv)")
        with _user_errors():  # every file written before anything is printed: a closed pipe cannot cut it short
            done = export(from_run_dirs(run_dirs), out_dir, env[0])
            tactics = tactic_diagnostics.export(tactic_diagnostics.from_run_dirs(run_dirs), out_dir, env[0])
            path, rows = forward.export(forward.from_run_dirs(run_dirs), out_dir, env[0])
        out.print(f"{done.path}: {done.rows} rows ({done.added} new, {done.changed} changed)", soft_wrap=True)
        _print_tactics(*tactics)
        if rows:
            out.print(f"{path}: {rows} rows of forward distance per evaluation episode", soft_wrap=True)
        return
    written = []  # (evaluations, runs file, tactics) per env, printed once every file is written
    with _user_errors():
        db = ResultsDB.open_existing(workspace)
        for name in env or sorted({r["env"] for r in db.runs()}):
            done = export(db, out_dir, name, include_unfinished=not finished_only)
            ran = export_runs(db, out_dir, name, include_unfinished=not finished_only)
            written.append(
                (done, ran, tactic_diagnostics.export(db, out_dir, name, include_unfinished=not finished_only))
            )
    for done, ran, tactics in written:
        out.print(
            f"{done.path}: {done.rows} rows ({done.added} new, {done.changed} changed, "
            f"{done.kept} kept from the file"
            + (f", {done.dropped} of replaced runs dropped)" if done.dropped else ")"),
            soft_wrap=True,
        )
        out.print(f"{ran}: what ran, where and for how long", soft_wrap=True)
        _print_tactics(*tactics)


def _print_tactics(path: Path, rows: int) -> None:
    if rows:
        out.print(f"{path}: {rows} rows of per-tactic entropy and temperature", soft_wrap=True)


@app.command()
def plot(
    run_dirs: Annotated[
        list[Path] | None,
        typer.Argument(help="With --diagnostics: bsn run directories to draw.", metavar="RUN_DIRS"),
    ] = None,
    workspace: Annotated[Path, typer.Option(help="Workspace with results.db.")] = Path("workspace"),
    env: Annotated[list[str] | None, typer.Option(help="Envs to plot (default: all there are).")] = None,
    out_dir: Annotated[
        Path | None, typer.Option(help="Where to write (default: WORKSPACE/plots, or beside each CSV).")
    ] = None,
    finished_only: Annotated[bool, typer.Option(help="Leave out runs still running or interrupted.")] = False,
    csv: Annotated[
        list[Path] | None, typer.Option("--csv", help="Draw from this ENV_evaluations.csv instead of results.db.")
    ] = None,
    from_dir: Annotated[
        Path | None, typer.Option("--from", help="Draw from every ENV_evaluations.csv in this folder.")
    ] = None,
    reference: Annotated[
        list[str] | None,
        typer.Option(
            help="The algorithm every other is compared with (difference, P(better)); repeat for several "
            "tables; REF=A,B compares only A and B with REF. Default: sac."
        ),
    ] = None,
    diagnostics: Annotated[
        bool,
        typer.Option(
            "--diagnostics",
            help="Draw each tactic's entropy and temperature against steps (ENV_tactics.png): of RUN_DIRS "
            "alone, or of the workspace's bsn runs beside its curves (with --from or --csv it is drawn, "
            "mean over seeds, wherever `bsn results export` left an ENV_tactics.csv).",
        ),
    ] = False,
) -> None:
    """Learning curves (mean and 95% bootstrap CI over seeds; every seed in ENV_seeds.png) and tables of
    returns and of each algorithm against --reference, per env; from results.db or from the CSVs
    `bsn results export` writes (with the forward distance per episode the same way, ENV_forward.*,
    where an ENV_forward.csv lies beside them)."""
    from bsn.study import figures

    def log(message: str) -> None:
        out.print(message, markup=False, soft_wrap=True)

    def warn(message: str) -> None:
        err.print(message, markup=False, soft_wrap=True)

    reference = reference or ["sac"]
    target = out_dir or workspace / "plots"
    with _user_errors():
        if run_dirs:
            if not diagnostics:
                raise _fail("run directories are drawn with --diagnostics")
            figures.from_run_dirs(run_dirs, target, log)
        elif csv or from_dir:
            figures.from_csvs(csv or [], from_dir, env or [], out_dir, reference, diagnostics, log, warn)
        else:
            figures.from_workspace(workspace, env or [], target, reference, finished_only, diagnostics, log, warn)


@app.command()
def demo(
    out_dir: Annotated[Path, typer.Option("-o", "--out-dir", help="Where to write the results.")] = Path("out"),
    specs_dir: Annotated[Path | None, typer.Option(help="Folder of specs (default: the checkout's specs/).")] = None,
    train_steps: Annotated[int | None, typer.Option(help="hopper_3p training steps (0 skips training).")] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """The default job: validate the shipped specs, draw the paper's BSNs, train hopper_3p briefly."""
    from bsn.quickstart import SPECS_DIR, run_demo

    with _user_errors():
        run_demo(out_dir, log=out.print, specs_dir=specs_dir or SPECS_DIR, train_steps=train_steps, progress=progress)


if __name__ == "__main__":  # pragma: no cover
    app()
