"""Every bad-input case of `bsn validate`: the message and its FILE:LINE:COL position."""

import pytest

import bsn
from bsn.errors import SpecError
from conftest import FIXTURES


def problems_of(path):
    """All problems of a spec file, from loading through resolution."""
    try:
        spec = bsn.load_spec(path)
    except SpecError as exc:
        return exc.problems
    _, problems = bsn.check(spec)
    return problems


def only(problems):
    assert len(problems) == 1, [str(p) for p in problems]
    return problems[0]


def at(problems, path):
    """The one problem at `path`; others (e.g. the actuators a bad selector leaves unclaimed) may exist."""
    hits = [p for p in problems if p.path == path]
    assert len(hits) == 1, [str(p) for p in problems]
    return hits[0]


HOPPER = """
name: h
robot: {env: Hopper-v5}
tactics:
"""


def test_sound_spec_has_no_problems(write_spec):
    path = write_spec(
        HOPPER
        + """
  - {name: hip, actuators: [thigh_joint]}
  - {name: knee, actuators: [1], parents: [hip]}
  - {name: ankle, actuators: ["foot_.*"], parents: [knee]}
"""
    )
    graph = bsn.resolve(bsn.load_spec(path))
    assert [n.action_indices for n in graph.nodes] == [(0,), (1,), (2,)]
    assert graph.levels == [["hip"], ["knee"], ["ankle"]]


def test_unknown_key(write_spec):
    p = only(problems_of(write_spec(HOPPER + "  - {name: hip, actuators: [0, 1, 2], parant: [x]}\n")))
    assert "unknown key 'parant'" in p.message and "parents" in p.message
    assert (p.line, p.col, p.path) == (4, 39, "tactics[0].parant")


def test_wrong_type(write_spec):
    p = only(problems_of(write_spec(HOPPER + "  - {name: hip, actuators: [0, 1, 2], parents: hip}\n")))
    assert p.path == "tactics[0].parents" and "list" in p.message
    assert (p.line, p.col) == (4, 48)


def test_missing_required_key(write_spec):
    p = only(problems_of(write_spec("name: h\nrobot: {env: Hopper-v5}\n")))
    assert "missing required key 'tactics'" in p.message and p.line == 1


def test_robot_needs_exactly_one_source(write_spec):
    p = only(
        problems_of(write_spec("name: h\nrobot: {env: Hopper-v5, mjcf: a.xml}\ntactics: [{name: a, actuators: [0]}]\n"))
    )
    assert "exactly one" in p.message and p.path == "robot" and p.line == 2


def test_unknown_env_id_lists_close_matches(write_spec):
    path = write_spec("name: h\nrobot:\n  env: Hoper-v5\ntactics: [{name: a, actuators: [0]}]\n")
    p = only(problems_of(path))
    assert "unknown Gymnasium env id 'Hoper-v5'" in p.message and "Hopper-v5" in p.message
    assert (p.line, p.col, p.path) == (3, 8, "robot.env")


def test_missing_model_file(write_spec):
    p = only(problems_of(write_spec("name: h\nrobot: {mjcf: nowhere.xml}\ntactics: [{name: a, actuators: [0]}]\n")))
    assert "nowhere.xml" in p.message and "not found" in p.message
    assert (p.line, p.path) == (2, "robot.mjcf")


def test_mjcf_parse_error_names_the_file(write_spec, tmp_path):
    (tmp_path / "bad.xml").write_text("<mujoco><worldbody><body></mujoco>")
    p = only(problems_of(write_spec("name: h\nrobot: {mjcf: bad.xml}\ntactics: [{name: a, actuators: [0]}]\n")))
    assert "bad.xml" in p.message and "cannot load MJCF" in p.message


def test_urdf_parse_error_names_the_file(write_spec, tmp_path):
    (tmp_path / "bad.urdf").write_text("<robot name='x'><link name='a'></robot>")
    p = only(problems_of(write_spec("name: h\nrobot: {urdf: bad.urdf}\ntactics: [{name: a, actuators: [0]}]\n")))
    assert "bad.urdf" in p.message and "cannot load URDF" in p.message and "line 1" in p.message
    assert (p.line, p.path) == (2, "robot.urdf")


def test_robot_without_actuators(write_spec, tmp_path):
    (tmp_path / "empty.xml").write_text(
        "<mujoco><worldbody><body name='b'><geom size='1'/></body></worldbody></mujoco>"
    )
    p = only(problems_of(write_spec("name: h\nrobot: {mjcf: empty.xml}\ntactics: [{name: a, actuators: [0]}]\n")))
    assert "no actuators" in p.message


def test_index_out_of_range(write_spec):
    p = only(problems_of(write_spec(HOPPER + "  - {name: hip, actuators: [0, 1, 2, 7]}\n")))
    assert "index 7 is out of range" in p.message and "3 actuators" in p.message
    assert (p.line, p.col, p.path) == (4, 38, "tactics[0].actuators[3]")


def test_range_selector(write_spec):
    graph = bsn.resolve(bsn.load_spec(write_spec(HOPPER + "  - {name: all, actuators: ['0..2']}\n")))
    assert graph.node("all").action_indices == (0, 1, 2)
    p = at(problems_of(write_spec(HOPPER + "  - {name: all, actuators: ['0..3']}\n")), "tactics[0].actuators[0]")
    assert "range '0..3' is out of range" in p.message


def test_unknown_actuator_name_lists_close_names(write_spec):
    problems = problems_of(write_spec(HOPPER + "  - {name: hip, actuators: [thigh_jont, 1, 2]}\n"))
    assert "thigh_joint (index 0)" in at(problems, "tactics").message  # left unclaimed, also reported
    p = at(problems, "tactics[0].actuators[0]")
    assert "unknown actuator 'thigh_jont'" in p.message and "thigh_joint" in p.message
    assert (p.line, p.col, p.path) == (4, 29, "tactics[0].actuators[0]")


def test_pattern_matching_nothing(write_spec):
    p = only(problems_of(write_spec(HOPPER + "  - {name: hip, actuators: ['arm_.*', 0, 1, 2]}\n")))
    assert "pattern 'arm_.*' matches no actuator" in p.message
    assert (p.line, p.col) == (4, 29)


def test_actuator_claimed_by_two_tactics_names_both(write_spec):
    path = write_spec(
        HOPPER + "  - {name: hip, actuators: [0, 1]}\n  - {name: knee, actuators: [1, 2], parents: [hip]}\n"
    )
    p = only(problems_of(path))
    assert "'leg_joint' (index 1) is claimed by two tactics: 'hip' and 'knee'" in p.message
    assert (p.line, p.col, p.path) == (5, 30, "tactics[1].actuators[0]")


def test_unclaimed_actuators_are_an_error(write_spec):
    p = only(problems_of(write_spec(HOPPER + "  - {name: hip, actuators: [thigh_joint]}\n")))
    assert "not claimed by any tactic" in p.message
    assert "leg_joint (index 1)" in p.message and "foot_joint (index 2)" in p.message
    assert (p.line, p.col, p.path) == (3, 1, "tactics")


def test_unknown_parent(write_spec):
    path = write_spec(HOPPER + "  - {name: hip, actuators: [0]}\n  - {name: knee, actuators: [1, 2], parents: [hp]}\n")
    p = only(problems_of(path))
    assert "unknown parent 'hp'" in p.message and "hip" in p.message
    assert (p.line, p.col, p.path) == (5, 47, "tactics[1].parents[0]")


def test_self_loop(write_spec):
    p = only(problems_of(write_spec(HOPPER + "  - {name: hip, actuators: [0, 1, 2], parents: [hip]}\n")))
    assert "itself as a parent" in p.message and (p.line, p.col, p.path) == (4, 49, "tactics[0].parents[0]")


def test_cycle_is_printed(write_spec):
    path = write_spec(
        HOPPER
        + """
  - {name: hip, actuators: [0], parents: [ankle]}
  - {name: knee, actuators: [1], parents: [hip]}
  - {name: ankle, actuators: [2], parents: [knee]}
"""
    )
    p = only(problems_of(path))
    assert "cycle in the strategy network" in p.message
    cycle = p.message.split(": ", 1)[1].split(" -> ")
    assert cycle[0] == cycle[-1] and set(cycle) == {"hip", "knee", "ankle"}
    assert (p.line, p.col, p.path) == (5, 43, "tactics[0].parents[0]")  # the edge that closes it


def test_duplicate_tactic_names(write_spec):
    path = write_spec(HOPPER + "  - {name: hip, actuators: [0]}\n  - {name: hip, actuators: [1, 2]}\n")
    p = only(problems_of(path))
    assert "duplicate tactic name 'hip' (first defined on line 4)" in p.message
    assert (p.line, p.col, p.path) == (5, 12, "tactics[1].name")


def test_tactic_with_no_actuators(write_spec):
    path = write_spec(
        HOPPER + "  - {name: hip, actuators: [0, 1, 2]}\n  - {name: idle, actuators: [], parents: [hip]}\n"
    )
    p = only(problems_of(path))
    assert "tactic 'idle' has no actuators" in p.message
    assert (p.line, p.col, p.path) == (5, 29, "tactics[1].actuators")


def test_out_of_model_order_is_an_error_not_a_silent_reorder(write_spec):
    p = only(problems_of(write_spec(HOPPER + "  - {name: all, actuators: [foot_joint, thigh_joint, leg_joint]}\n")))
    assert "not in the model's order" in p.message
    assert "[thigh_joint, leg_joint, foot_joint]" in p.message and p.path == "tactics[0].actuators"


def test_all_problems_are_reported_together(write_spec):
    path = write_spec(
        HOPPER
        + """
  - {name: hip, actuators: [9]}
  - {name: hip, actuators: [nope], parents: [ghost]}
"""
    )
    messages = " | ".join(p.message for p in problems_of(path))
    for expected in (
        "duplicate tactic name",
        "unknown parent 'ghost'",
        "index 9",
        "unknown actuator 'nope'",
        "not claimed",
    ):
        assert expected in messages


def test_unnamed_motors_resolve_through_their_joint(write_spec):
    graph = bsn.resolve(
        bsn.load_spec(write_spec("name: w\nrobot: {env: Walker2d-v5}\ntactics:\n  - {name: all, actuators: ['.*']}\n"))
    )
    assert graph.node("all").actuator_names[:3] == ("thigh_joint", "leg_joint", "foot_joint")


def test_mjcf_names_tendons_sites_and_both_name_kinds(write_spec):
    path = write_spec(f"""
name: arm
robot: {{mjcf: {FIXTURES / "arm_tendon.xml"}}}
tactics:
  - {{name: base, actuators: [thruster]}}
  - {{name: shoulder, actuators: [shoulder_pitch, shoulder_roll], parents: [base]}}
  - {{name: elbow, actuators: [elbow_motor, coupling], parents: [shoulder]}}
""")
    graph = bsn.resolve(bsn.load_spec(path))
    assert graph.node("shoulder").action_indices == (0, 1)  # pitch_motor selected by its joint's name
    assert graph.node("elbow").action_indices == (2, 3)  # an actuator name and a tendon name
    assert graph.node("base").action_indices == (4,)  # a site transmission
    assert list(graph.action_low) == [-1, -2, -0.5, -1, 0]


def test_urdf_actuated_joints(write_spec):
    path = write_spec(f"""
name: arm
robot: {{urdf: {FIXTURES / "arm.urdf"}}}
tactics:
  - {{name: arm, actuators: [shoulder, elbow]}}
  - {{name: hand, actuators: [finger_a_joint], parents: [arm]}}
""")
    graph = bsn.resolve(bsn.load_spec(path))
    assert graph.action_dim == 3  # fixed and mimic joints are not actuators
    p = at(
        problems_of(write_spec(path.read_text().replace("finger_a_joint", "finger_b_joint"), "b.yaml")),
        "tactics[1].actuators[0]",
    )
    assert "unknown actuator 'finger_b_joint'" in p.message


def test_env_without_mujoco_model_selects_by_index(write_spec):
    graph = bsn.resolve(
        bsn.load_spec(write_spec("name: p\nrobot: {env: Pendulum-v1}\ntactics: [{name: a, actuators: [0]}]\n"))
    )
    assert graph.action_dim == 1 and list(graph.action_high) == [2.0]
    p = at(
        problems_of(
            write_spec("name: p\nrobot: {env: Pendulum-v1}\ntactics: [{name: a, actuators: [torque]}]\n", "n.yaml")
        ),
        "tactics[0].actuators[0]",
    )
    assert "no names" in p.message and "index 0..0" in p.message


@pytest.mark.parametrize("spec", sorted(p.name for p in (FIXTURES.parent.parent / "specs").glob("*.yaml")))
def test_shipped_specs_are_valid(spec):
    path = FIXTURES.parent.parent / "specs" / spec
    assert path.read_text().startswith("# yaml-language-server: $schema=bsn-spec.schema.json")
    graph = bsn.resolve(bsn.load_spec(path))
    assert sorted(i for n in graph.nodes for i in n.action_indices) == list(range(graph.action_dim))
