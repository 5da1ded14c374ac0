import json

import pytest
from typer.testing import CliRunner

from bsn_cli.main import app
from conftest import SPECS

runner = CliRunner()


def test_validate_all_shipped_specs():
    shipped = (
        sorted(SPECS.glob("*.yaml")) + sorted(SPECS.glob("ablations/*.yaml")) + sorted(SPECS.glob("crossq/*.yaml"))
    )
    assert len(shipped) >= 15
    result = runner.invoke(app, ["validate", *map(str, shipped)])
    assert result.exit_code == 0, result.output
    assert "ok" in result.stdout and "levels: abdomen | right_leg, left_leg, right_arm, left_arm" in result.stdout


def test_validate_reports_problems_and_exits_1(write_spec):
    path = write_spec("name: h\nrobot: {env: Hopper-v5}\ntactics:\n  - {name: a, actuators: [0, 1, 5]}\n")
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 1
    assert f"{path}:4:33: tactics[0].actuators[2]: actuator index 5 is out of range" in result.stderr
    assert "Traceback" not in result.output


def test_validate_missing_file_is_a_message_not_a_traceback(tmp_path):
    result = runner.invoke(app, ["validate", str(tmp_path / "none.yaml")])
    assert result.exit_code == 1 and "file not found" in result.stderr
    assert result.exception is None or isinstance(result.exception, SystemExit)


def test_schema_is_json_and_matches_the_shipped_file():
    result = runner.invoke(app, ["schema"])
    assert result.exit_code == 0
    schema = json.loads(result.stdout)
    assert set(schema["properties"]) >= {"name", "robot", "tactics", "policy", "train"}
    shipped = json.loads((SPECS / "bsn-spec.schema.json").read_text())
    assert shipped == schema, "specs/bsn-spec.schema.json is stale: run `bsn schema -o specs/bsn-spec.schema.json`"


def test_draw_bad_format(tmp_path):
    result = runner.invoke(app, ["draw", str(SPECS / "hopper_3p.yaml"), "-o", str(tmp_path / "x.gif")])
    assert result.exit_code == 1 and "unsupported format" in result.stderr


def test_demo_draws_the_papers_three_networks(tmp_path):
    result = runner.invoke(app, ["demo", "-o", str(tmp_path), "--specs-dir", str(SPECS), "--train-steps", "0"])
    assert result.exit_code == 0, result.output
    # scripts/setup.sh installs Graphviz, so the three diagrams must be there.
    assert {p.name for p in tmp_path.iterdir()} >= {"hopper_3p.png", "walker2d_5p.png", "humanoid_5p.png"}


def test_demo_trains_and_writes_a_learning_curve(tmp_path):
    result = runner.invoke(
        app, ["demo", "-o", str(tmp_path), "--specs-dir", str(SPECS), "--train-steps", "300", "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    run = tmp_path / "hopper_3p_run"
    assert (run / "curve.png").is_file() and (run / "metrics.csv").is_file() and "evaluation returns" in result.stdout


def test_train_smoke_and_resume_through_the_cli(tmp_path):
    args = [
        "train",
        str(SPECS / "hopper_3p.yaml"),
        "--steps",
        "300",
        "--run-dir",
        str(tmp_path / "r"),
        "--set",
        "train.random_steps=100",
        "--set",
        "train.learning_starts=256",
        "--eval-every",
        "150",
        "--eval-episodes",
        "1",
        "--threads",
        "1",
        "--no-progress",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "finished at step 300" in result.stdout and (tmp_path / "r" / "curve.png").is_file()
    again = runner.invoke(app, args)
    assert again.exit_code == 1 and "already holds a run" in again.stderr
    assert json.loads((tmp_path / "r" / "config.json").read_text())["threads"] == 1
    other = runner.invoke(app, ["train", "--resume", str(tmp_path / "r"), "--threads", "2", "--no-progress"])
    assert other.exit_code == 1 and "recorded torch threads; do not pass --threads" in other.stderr
    more = runner.invoke(app, ["train", "--resume", str(tmp_path / "r"), "--steps", "350", "--no-progress"])
    assert more.exit_code == 0 and "resuming hopper_3p at step 300" in more.stdout


def test_train_rejects_an_mjcf_robot_clearly(write_spec):
    from conftest import FIXTURES

    spec = write_spec(
        f"name: arm\nrobot: {{mjcf: {FIXTURES / 'arm_tendon.xml'}}}\ntactics:\n  - {{name: all, actuators: ['0..4']}}\n"
    )
    result = runner.invoke(app, ["train", str(spec), "--steps", "10", "--no-progress"])
    assert result.exit_code == 1 and "training needs a reward: give the robot a task" in result.stderr


def test_sigterm_stops_bsn_train_with_a_checkpoint_to_resume(write_spec, tmp_path):
    """`timeout` or a batch scheduler ends `bsn train` with SIGTERM: it stops as Ctrl-C does."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from bsn.storage.checkpoint import step_of
    from bsn.storage.run_dir import RunDir
    from conftest import TINY_HOPPER

    spec = write_spec(
        TINY_HOPPER + "train: {random_steps: 100, learning_starts: 100, batch_size: 32, compile: false}\n"
    )
    run_dir = tmp_path / "run"
    command = [sys.executable, "-m", "bsn_cli.main", "train", str(spec), "--steps", "50000", "--run-dir", str(run_dir)]
    command += ["--eval-every", "500", "--eval-episodes", "1", "--threads", "1", "--no-progress"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.Popen(
        command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        evaluations, deadline = run_dir / "evaluations.csv", time.monotonic() + 300
        while not (evaluations.exists() and len(evaluations.read_text().splitlines()) > 2):
            assert proc.poll() is None, f"exited {proc.returncode} before training got going"
            assert time.monotonic() < deadline, "no two evaluations in time"
            time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=120)
    finally:  # never leave a run going on the CI machine's cores
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130 and "Traceback" not in stderr, stderr
    assert "interrupted at step" in stdout and f"continue with: bsn train --resume {run_dir}" in stdout
    saved = RunDir(run_dir).checkpoints()
    assert saved and 1000 <= step_of(saved[-1]) < 50000  # written at the stop, not only at 25k


@pytest.mark.parametrize(
    "args, option",
    [
        (["train", "SPEC", "--seed", "-1"], "--seed"),
        (["train", "SPEC", "--steps", "0"], "--steps"),
        (["train", "SPEC", "--eval-episodes", "0"], "--eval-episodes"),
        (["eval", "RUN", "--episodes", "0"], "--episodes"),
        (["eval", "RUN", "--episodes", "-1"], "--episodes"),
        (["eval", "RUN", "--seed", "-1"], "--seed"),
        (["codegen", "SPEC", "-o", "x.py", "--obs-dim", "0"], "--obs-dim"),
        (["compare", "--env", "Hopper-v5", "--algos", "sb3-sac", "--seeds", "0"], "--seeds"),
        (["compare", "--env", "Hopper-v5", "--algos", "sb3-sac", "--workers", "0"], "--workers"),
    ],
)
def test_out_of_range_options_are_refused_before_anything_runs(tmp_path, args, option):
    args = [str(SPECS / "hopper_1p.yaml") if a == "SPEC" else str(tmp_path) if a == "RUN" else a for a in args]
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and f"Invalid value for '{option}'" in result.output
    assert not list(tmp_path.iterdir())  # nothing was written


def test_compare_with_nothing_to_run_is_an_error(tmp_path):
    result = runner.invoke(
        app, ["compare", "--env", "Hopper-v5", "--algos", " , ", "--workspace", str(tmp_path / "ws")]
    )
    assert result.exit_code == 1 and "--algos: nothing to run" in result.stderr


def test_schema_into_a_missing_folder_is_a_message(tmp_path):
    result = runner.invoke(app, ["schema", "-o", str(tmp_path / "no" / "schema.json")])
    assert result.exit_code == 1 and "cannot write" in result.stderr and "No such file or directory" in result.stderr


def test_every_bsn_error_shares_one_base_and_a_bug_keeps_its_traceback(monkeypatch, tmp_path):
    """The CLI turns bsn's errors (one base class) into one line and exit 1, and lets Python's own
    exceptions through: a bug in a command is not disguised as a user error."""
    from bsn.errors import BsnError, RobotModelError, SpecError, UsageError
    from bsn.extras import MissingExtra
    from bsn.graph.draw import DrawError
    from bsn.graph.suggest import SuggestError
    from bsn.spec.overrides import OverrideError
    from bsn.storage.checkpoint import CheckpointError
    from bsn.storage.run_dir import RunError
    from bsn.study.compare import CompareError
    from bsn.study.evaluations import EvaluationsError
    from bsn.study.results import ResultsError
    from bsn.training.envs import EnvError
    from bsn.training.trainer import TrainingError

    for kind in (RobotModelError, SpecError, UsageError, MissingExtra, DrawError, SuggestError, CheckpointError,
                 RunError, OverrideError, CompareError, EvaluationsError, ResultsError, EnvError, TrainingError):  # fmt: skip
        assert issubclass(kind, BsnError), kind
    import bsn.graph.draw

    def broken(*args, **kwargs):
        raise ValueError("a bug, not a user error")

    monkeypatch.setattr(bsn.graph.draw, "draw", broken)  # the CLI imports it when the command runs
    result = runner.invoke(app, ["draw", str(SPECS / "hopper_3p.yaml"), "-o", str(tmp_path / "h.svg")])
    assert result.exit_code != 0 and isinstance(result.exception, ValueError)
