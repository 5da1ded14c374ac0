import json
import shutil

from typer.testing import CliRunner

from bsn_cli.main import app
from conftest import SPECS

runner = CliRunner()


def test_validate_all_shipped_specs():
    result = runner.invoke(app, ["validate", *map(str, sorted(SPECS.glob("*.yaml")))])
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
    result = runner.invoke(app, ["demo", "-o", str(tmp_path), "--specs-dir", str(SPECS)])
    assert result.exit_code == 0, result.output
    expected = {"hopper_3p.png", "walker2d_5p.png", "humanoid_5p.png"} if shutil.which("dot") else set()
    assert {p.name for p in tmp_path.iterdir()} >= expected
