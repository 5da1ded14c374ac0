"""`bsn suggest`: the paper's networks from Gymnasium's robots, fixtures, every shipped MJCF."""

import re
import time
from pathlib import Path

import gymnasium
import pytest
from typer.testing import CliRunner

import bsn
from bsn.graph.suggest import SuggestError, suggest, suggest_groups
from bsn.robots import load_robot
from bsn_cli.main import app
from conftest import FIXTURES, ROOT, SPECS


def structure(graph):
    """Names aside: the actuator sets of the tactics and the edges between them."""
    sets = {n.name: frozenset(n.action_indices) for n in graph.nodes}
    return set(sets.values()), {(sets[p], sets[n.name]) for n in graph.nodes for p in n.parents}


def resolve_text(text, tmp_path, name="suggested.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return bsn.resolve(bsn.load_spec(path))


@pytest.mark.parametrize(
    ("env", "options", "paper_spec"),
    [
        ("Hopper-v5", {}, "hopper_3p"),
        ("Walker2d-v5", {}, "walker2d_5p"),
        ("Humanoid-v5", {"nodes": 5}, "humanoid_5p"),
        ("Humanoid-v5", {"nodes": 9}, "humanoid_9p"),
        ("Hopper-v5", {"per": "limb"}, "hopper_1p"),
    ],
)
def test_reproduces_the_papers_networks(env, options, paper_spec, tmp_path):
    suggested = resolve_text(suggest(env=env, **options), tmp_path)
    assert structure(suggested) == structure(bsn.resolve(bsn.load_spec(SPECS / f"{paper_spec}.yaml")))


def test_output_is_commented_and_valid(tmp_path):
    text = suggest(env="Humanoid-v5", nodes=9)
    assert text.startswith("# yaml-language-server: $schema=")
    assert "# right_shin: right_knee (body right_shin)" in text
    assert "# parent right_thigh: body right_shin hangs from body right_thigh in the kinematic tree" in text
    assert "root-level limb (no actuated ancestor) attached to the hub lwaist" in text
    resolve_text(text, tmp_path)


def test_tendon_site_several_actuators_per_body_and_free_root(tmp_path):
    robot = load_robot(mjcf=FIXTURES / "arm_tendon.xml")
    assert robot.actuators[3].target_kind == "tendon" and robot.actuators[3].body == "upper"  # common ancestor
    assert robot.actuators[4].target_kind == "site" and robot.actuators[4].body == "base"
    groups = suggest_groups(robot)
    assert [(g.name, g.actuators, g.parent.name if g.parent else None) for g in groups] == [
        ("base", [4], None),
        ("upper", [0, 1, 3], "base"),
        ("lower", [2], "upper"),
    ]
    per_actuator = suggest_groups(robot, per="actuator")
    assert len(per_actuator) == 5
    chain = {g.name: g.parent.name if g.parent else None for g in per_actuator}
    assert chain["shoulder_roll"] == "pitch_motor" and chain["coupler"] == "shoulder_roll"  # same-body chain
    graph = resolve_text(suggest(mjcf=FIXTURES / "arm_tendon.xml"), tmp_path)
    assert graph.action_dim == 5


def test_urdf_with_fixed_mimic_and_transmissions(tmp_path):
    graph = resolve_text(suggest(urdf=FIXTURES / "arm.urdf"), tmp_path)
    assert [n.actuator_names for n in graph.nodes] == [("shoulder",), ("elbow",), ("finger_a_joint",)]
    assert graph.node("lower").parents == ("upper",)
    assert load_robot(urdf=FIXTURES / "arm_transmission.urdf").actuators[0].target == "elbow"


@pytest.mark.parametrize("structure_name", ["chain", "star"])
def test_structures(structure_name, tmp_path):
    graph = resolve_text(
        suggest(env="Walker2d-v5", structure=structure_name, per="actuator", roots="separate"), tmp_path
    )
    assert len(graph) == 6
    assert graph.depth == (6 if structure_name == "chain" else 2)


def test_roots_options():
    robot = load_robot(env="Walker2d-v5")
    assert len([g for g in suggest_groups(robot, roots="separate") if g.parent is None]) == 2
    merged = suggest_groups(robot, roots="merge")
    assert merged[0].actuators == [0, 3] and merged[0].parent is None


def test_nodes_cannot_exceed_groups():
    with pytest.raises(SuggestError, match="gives only 3 groups"):
        suggest(env="Hopper-v5", nodes=4)


def test_unparseable_models_name_the_file(tmp_path):
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody>")
    result = CliRunner().invoke(app, ["suggest", str(bad)])
    assert result.exit_code == 1 and "broken.xml: cannot load MJCF" in result.stderr
    bad_urdf = tmp_path / "broken.urdf"
    bad_urdf.write_text("<robot name='x'><link></robot>")
    result = CliRunner().invoke(app, ["suggest", str(bad_urdf)])
    assert result.exit_code == 1 and "broken.urdf: cannot load URDF" in result.stderr


def test_cli_writes_a_spec_that_validates(tmp_path):
    out = tmp_path / "w.yaml"
    result = CliRunner().invoke(app, ["suggest", "Walker2d-v5", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert CliRunner().invoke(app, ["validate", str(out)]).exit_code == 0


GYM_ASSETS = sorted((Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets").glob("*.xml"))


@pytest.mark.parametrize("xml", GYM_ASSETS, ids=[p.name for p in GYM_ASSETS])
def test_every_gymnasium_mjcf(xml, tmp_path):
    start = time.perf_counter()
    graph = resolve_text(suggest(mjcf=xml), tmp_path)
    assert time.perf_counter() - start < 5
    assert sorted(i for n in graph.nodes for i in n.action_indices) == list(range(graph.action_dim))


THIRD = sorted((ROOT / "third_party").glob("*/dm_control/suite/*.xml")) + sorted(
    (ROOT / "third_party").glob("playground-*/mujoco_playground/_src/locomotion/*/xmls/*_mjx*feetonly.xml")
)


@pytest.mark.skipif(not THIRD, reason="run scripts/fetch_robot_models.sh for the dm_control and playground models")
def test_offline_robot_zoo(tmp_path):
    checked = 0
    for xml in THIRD:
        try:
            text = suggest(mjcf=xml)
        except (bsn.RobotModelError, SuggestError) as exc:
            # Fragments that need their scene file, and suite models built in code, have nothing to suggest.
            assert "not found in" in str(exc) or "no actuators" in str(exc), str(exc)
            continue
        graph = resolve_text(text, tmp_path, xml.stem + ".yaml")
        assert sorted(i for n in graph.nodes for i in n.action_indices) == list(range(graph.action_dim))
        checked += 1
    assert checked >= 15


def test_new_robot_workflow_suggest_validate_train(tmp_path):
    """A quadruped whose mesh file is missing, wrapped in Ant-v5: suggested, validated, trained briefly."""
    import warnings

    from bsn.training.trainer import train

    spec_path = tmp_path / "quadruped.yaml"
    text = suggest(mjcf=FIXTURES / "quadruped_meshes.xml", wrap_env="Ant-v5", relative_to=tmp_path)
    assert "robot: {env: Ant-v5, kwargs: {xml_file: " in text
    spec_path.write_text(
        text + "train: {random_steps: 64, learning_starts: 64, batch_size: 32, eval_every: 100, "
        "eval_episodes: 1}\npolicy: {hidden: [32, 32]}\n"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the missing-mesh notice
        graph = bsn.resolve(bsn.load_spec(spec_path))
        assert graph.action_dim == 8 and list(graph.action_low[:2]) == pytest.approx([-0.8, -1.5])
        result = train(spec_path, steps=120, run_dir=tmp_path / "run", threads=1, progress=False, log=lambda *_: None)
    assert result.step == 120 and result.evaluations


def _link(name: str) -> str:
    inertia = '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
    return f'<link name="{name}"><inertial><mass value="1"/>{inertia}</inertial></link>'


def _joint(name: str, parent: str, child: str) -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    )


@pytest.mark.parametrize(
    "body, message",
    [
        (
            _link("a")
            + _link("b")
            + _link("c")
            + _joint("ab", "a", "b")
            + _joint("bc", "b", "c")
            + _joint("ca", "c", "a"),
            "its links form a cycle: a -> b -> c -> a",
        ),
        (
            _link("a") + _link("b") + _joint("ab", "a", "b") + _joint("bb", "b", "b"),
            "joint 'bb' connects link 'b' to itself",
        ),
        (_link("a") + _link("b") + _link("b") + _joint("ab", "a", "b"), "two links are named 'b'"),
        (
            _link("a") + _link("b") + _link("c") + _joint("j", "a", "b") + _joint("j", "b", "c"),
            "two joints are named 'j'",
        ),
        (
            _link("a") + _link("b") + _link("c") + _joint("ab", "a", "b") + _joint("cb", "c", "b"),
            "link 'b' is the child of two joints, 'ab' and 'cb'",
        ),
        (_link("a") + _joint("ax", "a", "x"), "joint 'ax' names link 'x', which does not exist"),
    ],
    ids=["cycle", "self-loop", "two links", "two joints", "two parents", "unknown link"],
)
def test_a_urdf_that_is_not_a_tree_is_refused_by_suggest_validate_and_the_tasks(tmp_path, body, message):
    from bsn.errors import RobotModelError
    from bsn.robots.urdf_model import load_urdf
    from bsn.spec.tasks import ReachTask
    from bsn.tasks.model import build

    path = tmp_path / "bad.urdf"
    path.write_text(f'<robot name="r">{body}</robot>')
    for attempt in (lambda: suggest(urdf=path), lambda: load_urdf(path), lambda: build(path, ReachTask())):
        with pytest.raises(RobotModelError, match=re.escape(message)):
            attempt()


def test_an_empty_urdf_and_a_2000_link_chain(tmp_path):
    from bsn.errors import RobotModelError

    empty = tmp_path / "empty.urdf"
    empty.write_text("")
    with pytest.raises(RobotModelError, match="the file is empty"):
        suggest(urdf=empty)
    chain = tmp_path / "chain.urdf"
    links = "".join(_link(f"l{i}") for i in range(2001))
    chain.write_text(
        f'<robot name="c">{links}{"".join(_joint(f"j{i}", f"l{i}", f"l{i + 1}") for i in range(2000))}</robot>'
    )
    text = suggest(urdf=chain)  # walked iteratively: no RecursionError
    assert "2000 actuators in 2000 tactics" in text and "parents: [l1999]" in text


def test_a_cycle_through_2000_links_is_named_by_its_ends_and_its_length(tmp_path):
    from bsn.errors import RobotModelError
    from bsn.robots.urdf_model import load_urdf

    ring = tmp_path / "ring.urdf"
    links = "".join(_link(f"l{i}") for i in range(2000))
    joints = "".join(_joint(f"j{i}", f"l{i}", f"l{(i + 1) % 2000}") for i in range(2000))
    ring.write_text(f'<robot name="r">{links}{joints}</robot>')
    with pytest.raises(RobotModelError) as err:
        load_urdf(ring)
    message = str(err.value)
    assert message.endswith(
        "its links form a cycle (2,000 links): l0 -> l1 -> l2 -> l3 -> l4 -> ... -> l1996 -> l1997 -> l1998 -> l1999 -> l0"
    )
