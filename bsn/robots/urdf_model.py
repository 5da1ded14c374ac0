"""Read actuated joints and the link tree of a URDF with yourdfpy.

URDF files from public robot collections are often not strictly valid XML (an undeclared
`xacro:` prefix, a stray `&`, an unknown entity, text after the root). ROS's urdfdom,
pybullet and MuJoCo read them all with TinyXML2, which does not check namespaces or
entities, so bsn accepts what TinyXML2 accepts (MuJoCo's parser is the judge) and reads it
with lxml's recovering parser, with a warning; what TinyXML2 refuses too (a mismatched or
unclosed tag, a truncated file) is an error with lxml's line and message.
"""

from __future__ import annotations

import io
import re
import warnings
from pathlib import Path

import numpy as np

from bsn.errors import RobotModelError
from bsn.robots.model import Actuator, Body, RobotModel


def _tinyxml_error(path: Path) -> str | None:
    """MuJoCo's (TinyXML2's) XML error for the file, or None when it parses as XML."""
    import mujoco

    try:
        mujoco.MjSpec.from_file(str(path))
    except Exception as exc:
        message = str(exc)
        return message if "XML parse error" in message else None  # other errors are URDF content
    return None


def read_urdf_xml(path: str | Path):
    """The URDF's root element (lxml). Raises RobotModelError naming the file; warns when the file
    is not well-formed XML but is read the way ROS, pybullet and MuJoCo read it."""
    from lxml import etree

    path = Path(path)
    if not path.is_file():
        raise RobotModelError(f"{path}: URDF file not found")
    try:
        root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True)).getroot()
    except (etree.XMLSyntaxError, OSError) as exc:  # OSError: bytes that do not fit the declared encoding
        if _tinyxml_error(path) is not None:
            raise RobotModelError(f"{path}: cannot load URDF: {exc}") from None
        # Decoded here, so the declaration (whose encoding the bytes may not fit) goes.
        data = re.sub(r"^\s*<\?xml[^>]*\?>", "", path.read_bytes().decode("utf-8", errors="replace").lstrip("\ufeff"))
        if not data.strip():
            raise RobotModelError(f"{path}: cannot load URDF: the file is empty") from None
        parser = etree.XMLParser(recover=True, resolve_entities=False, no_network=True)
        try:
            root = etree.fromstring(data.encode(), parser)
        except etree.XMLSyntaxError:
            root = None
        if root is None:
            raise RobotModelError(f"{path}: cannot load URDF: {exc}") from None
        recovered = f"{path}: not well-formed XML ({exc}); read as ROS, pybullet and MuJoCo read it"
    else:
        recovered = None
    if root.tag != "robot":
        raise RobotModelError(f"{path}: cannot load URDF: root element is <{root.tag}>, not <robot>")
    unexpanded = _xacro_line(root)
    if unexpanded is not None:
        raise RobotModelError(
            f"{path}: cannot load URDF: it is an unexpanded xacro file (line {unexpanded}); "
            f"run `xacro {path.name} > robot.urdf` first"
        )
    if recovered:
        _drop_unbound_prefixes(root)
        warnings.warn(recovered, stacklevel=3)
    _check_tree(root, path)
    return root


def _check_tree(root, path: Path) -> None:
    """Refuse what is not a kinematic tree (ROS's urdfdom and pybullet refuse it too): two links or
    two joints of one name, a joint naming a link that does not exist or itself as parent and child,
    a link with two parent joints, and a cycle of links."""
    links = [link.get("name") for link in root.findall("link")]
    for kind, names in (("link", links), ("joint", [j.get("name") for j in root.findall("joint")])):
        seen: set[str] = set()
        for name in names:
            if name in seen:
                raise RobotModelError(f"{path}: cannot load URDF: two {kind}s are named {name!r}")
            seen.add(name)
    known, parent_of = set(links), {}
    for joint in root.findall("joint"):
        name = joint.get("name")
        ends = [joint.find(end).get("link") if joint.find(end) is not None else None for end in ("parent", "child")]
        missing = [end for end in ends if end not in known]
        if missing:
            raise RobotModelError(
                f"{path}: cannot load URDF: joint {name!r} names link {missing[0]!r}, which does not exist"
            )
        parent, child = ends
        if parent == child:
            raise RobotModelError(f"{path}: cannot load URDF: joint {name!r} connects link {child!r} to itself")
        if child in parent_of:
            raise RobotModelError(
                f"{path}: cannot load URDF: link {child!r} is the child of two joints, "
                f"{parent_of[child][0]!r} and {name!r}: a URDF is a tree"
            )
        parent_of[child] = (name, parent)
    reaches_root: set[str] = set()
    for start in links:  # every link must reach a root by walking up: otherwise it sits on a cycle
        walked, on_walk, link = [start], {start}, start
        while link in parent_of and link not in reaches_root:
            link = parent_of[link][1]
            if link in on_walk:
                loop = list(reversed(walked[walked.index(link) :] + [link]))
                shown = loop if len(loop) <= 12 else [*loop[:5], "...", *loop[-5:]]
                size = f" ({len(loop) - 1:,} links)" if len(loop) > 12 else ""
                raise RobotModelError(f"{path}: cannot load URDF: its links form a cycle{size}: {' -> '.join(shown)}")
            walked.append(link)
            on_walk.add(link)
        reaches_root.update(walked)  # each link is walked up from once: a long chain is linear, not cubic


def _xacro_line(root) -> int | None:
    """The line of the first xacro macro, property or `${...}` expression, if any."""
    for element in root.iter():
        if not isinstance(element.tag, str):
            continue
        if "xacro" in element.tag or any("${" in v for v in element.attrib.values()):
            return element.sourceline
    return None


def _drop_unbound_prefixes(root) -> None:
    """Remove elements and attributes whose namespace prefix was never declared: a recovered tree
    keeps them as 'prefix:name', which no URDF reader knows and lxml cannot write back."""
    for element in list(root.iter()):
        if isinstance(element.tag, str) and ":" in element.tag and element.getparent() is not None:
            element.getparent().remove(element)
            continue
        for name in [n for n in element.attrib if ":" in n and not n.startswith("{")]:
            del element.attrib[name]


def actuated_joints(root) -> list[str]:
    """Names of the actuated joints in file order: non-fixed, non-mimic, and when the file has
    `<transmission>` elements, only the joints they drive."""
    driven = {j.get("name") for t in root.iter("transmission") for j in t.findall("joint")}
    return [
        j.get("name")
        for j in root.findall("joint")
        if j.get("type") != "fixed" and j.find("mimic") is None and (not driven or j.get("name") in driven)
    ]


def load_urdf(path: str | Path) -> RobotModel:
    """Actuators are the actuated joints (`actuated_joints`), in file order.

    Bounds are the joint's position limits where given (URDF states no actuator range);
    continuous joints and joints without limits are unbounded.
    """
    import yourdfpy
    from lxml import etree

    path = Path(path)
    root = read_urdf_xml(path)
    try:
        urdf = yourdfpy.URDF.load(io.BytesIO(etree.tostring(root)), build_scene_graph=False, load_meshes=False)
    except Exception as exc:  # lxml and yourdfpy raise many kinds
        raise RobotModelError(f"{path}: cannot load URDF: {exc}") from None
    robot = urdf.robot
    joints = {joint.name: joint for joint in robot.joints}
    actuators = []
    for name in actuated_joints(root):
        joint = joints[name]
        low, high = -np.inf, np.inf
        if joint.type != "continuous" and joint.limit is not None:
            if joint.limit.lower is not None and joint.limit.upper is not None:
                low, high = float(joint.limit.lower), float(joint.limit.upper)
        actuators.append(
            Actuator(
                index=len(actuators),
                name="",
                target=joint.name,
                target_kind="joint",
                body=joint.child,
                low=low,
                high=high,
            )
        )
    parent_of = {j.child: j.parent for j in robot.joints}
    joints_of: dict[str, list[str]] = {}
    for j in robot.joints:
        joints_of.setdefault(j.child, []).append(j.name)
    bodies = [Body(link.name, parent_of.get(link.name), tuple(joints_of.get(link.name, ()))) for link in robot.links]
    return RobotModel(source=str(path), actuators=actuators, bodies=bodies)
