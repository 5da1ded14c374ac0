import pytest

import bsn
from bsn.graph.draw import draw, tactic_colours, to_dot
from conftest import SPECS


@pytest.fixture(scope="module")
def walker():
    return bsn.resolve(bsn.load_spec(SPECS / "walker2d_5p.yaml"))


def test_dag_nodes_carry_tactic_and_actuator_names(walker):
    source = to_dot(walker).source
    assert "<B>hips</B>" in source and "thigh_joint<BR/>thigh_left_joint" in source
    for parent, child in [
        ("hips", "right_knee"),
        ("hips", "left_knee"),
        ("right_knee", "right_ankle"),
        ("left_knee", "left_ankle"),
    ]:
        assert f"t_{parent} -> t_{child}" in source
    assert source.count(" -> ") == 4  # no robot edges without --robot
    assert "cluster_robot" not in source


def test_robot_tree_colours_actuators_by_owner(walker):
    source = to_dot(walker, robot=True).source
    colours = tactic_colours(walker)
    assert len(set(colours.values())) == len(walker)
    assert "b_torso -> b_thigh" in source and "b_thigh -> b_leg" in source
    # actuator 3 (thigh_left_joint) belongs to 'hips' and sits in the table beside its body thigh_left
    line = next(line for line in source.splitlines() if line.strip().startswith("acts_thigh_left "))
    assert f'<TD BGCOLOR="{colours["hips"]}">thigh_left_joint [3] hips</TD>' in line
    assert "b_thigh_left -> acts_thigh_left" in source


def test_dot_file_output(walker, tmp_path):
    out = draw(walker, tmp_path / "w.dot", robot=True)
    assert out.read_text().startswith("digraph walker2d_5p")


def test_unsupported_format(walker, tmp_path):
    with pytest.raises(ValueError, match="unsupported format 'jpg'"):
        draw(walker, tmp_path / "w.jpg")


def test_renders_png_with_real_dot(walker, tmp_path):
    out = draw(walker, tmp_path / "w.png", robot=True)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
