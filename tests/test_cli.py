import json

from typer.testing import CliRunner

from bsn_cli.main import app
from conftest import SPECS

runner = CliRunner()


def test_validate_all_shipped_specs():
    shipped = sorted(SPECS.glob("*.yaml")) + sorted(SPECS.glob("ablations/*.yaml"))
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
    more = runner.invoke(app, ["train", "--resume", str(tmp_path / "r"), "--steps", "350", "--no-progress"])
    assert more.exit_code == 0 and "resuming hopper_3p at step 300" in more.stdout


def test_train_rejects_an_mjcf_robot_clearly(write_spec):
    from conftest import FIXTURES

    spec = write_spec(
        f"name: arm\nrobot: {{mjcf: {FIXTURES / 'arm_tendon.xml'}}}\ntactics:\n  - {{name: all, actuators: ['0..4']}}\n"
    )
    result = runner.invoke(app, ["train", str(spec), "--steps", "10", "--no-progress"])
    assert result.exit_code == 1 and "training needs a reward: give the robot a task" in result.stderr
