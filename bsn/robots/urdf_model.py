"""Read actuated joints and the link tree of a URDF with yourdfpy."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bsn.errors import RobotModelError
from bsn.robots.model import Actuator, Body, RobotModel


def load_urdf(path: str | Path) -> RobotModel:
    """Actuators are the non-fixed, non-mimic joints, in file order; when the file has
    `<transmission>` elements, only the joints they drive.

    Bounds are the joint's position limits where given (URDF states no actuator range);
    continuous joints and joints without limits are unbounded.
    """
    import yourdfpy

    path = Path(path)
    if not path.is_file():
        raise RobotModelError(f"{path}: URDF file not found")
    from lxml import etree

    # yourdfpy falls back to a recovering parser on broken XML; parse strictly first
    # so a malformed file is an error with its line, not a silently truncated robot.
    try:
        root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True)).getroot()
    except etree.XMLSyntaxError as exc:
        raise RobotModelError(f"{path}: cannot load URDF: {exc}") from None
    if root.tag != "robot":
        raise RobotModelError(f"{path}: cannot load URDF: root element is <{root.tag}>, not <robot>")
    try:
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    except Exception as exc:  # lxml and yourdfpy raise many kinds
        raise RobotModelError(f"{path}: cannot load URDF: {exc}") from None
    robot = urdf.robot
    # yourdfpy does not read <transmission>; take the driven joints from the XML ourselves.
    driven = {j.get("name") for t in root.iter("transmission") for j in t.findall("joint")}
    actuators = []
    for joint in robot.joints:
        if joint.type == "fixed" or joint.mimic is not None or (driven and joint.name not in driven):
            continue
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
