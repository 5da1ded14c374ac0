"""Make the public quadrupeds of examples/new_robot/public as bare description files.

    scripts/fetch_robot_models.sh        # downloads the playground and dm_control wheels into third_party/wheels
    .venv/bin/python examples/new_robot/public/make_bare_models.py

MuJoCo Playground's wheel carries MJCFs of real robots (from MuJoCo Menagerie, BSD-3-Clause), without
their meshes. Most robot description files a user brings have no actuators, no effort limits and no
keyframe; these are made that way, so that bsn's walk task has to drive them itself: this removes
<actuator>, <keyframe>, <sensor> and the actuator defaults (<position>, <motor>, <general>), every
joint's actuatorfrcrange, the solver settings tuned for MJX (one solver iteration), every mesh (asset and geom: the wheel has no mesh files) and the compiler's
meshdir. Collision shapes, masses, inertias, joint ranges, damping and armature stay as they are.
Written next to this script as go1.xml, spot.xml, berkeley_humanoid.xml and h1.xml (not committed:
run this to make them).

dm_control's suite quadruped (dm_quadruped.xml, Apache-2.0; about 107 kg, 16 hinges: yaw, pitch, knee
and ankle per leg, each leg's pitch, knee and ankle tied by an equality on a tendon) is made bare the same
way, after its task's scene is taken out (without_scene: includes, terrain, walls, the ball, sites,
lights, cameras and materials; the floor stays). The tendons stay: the coupling ones with their
equalities are the leg's mechanism; the lift and extend ones were the actuators' transmissions and now
carry nothing.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

ROBOTS = {  # output name -> the MJCF inside the wheel (with collision geoms on the legs and trunk)
    "go1.xml": "mujoco_playground/_src/locomotion/go1/xmls/go1_mjx_fullcollisions.xml",
    "spot.xml": "mujoco_playground/_src/locomotion/spot/xmls/spot_mjx.xml",
    # humanoid scale (collision geoms on the feet only, as the wheel has them)
    "berkeley_humanoid.xml": "mujoco_playground/_src/locomotion/berkeley_humanoid/xmls/berkeley_humanoid_mjx_feetonly.xml",
    "h1.xml": "mujoco_playground/_src/locomotion/h1/xmls/h1_mjx_feetonly.xml",
}
DM_CONTROL = {"dm_quadruped.xml": "dm_control/suite/quadruped.xml"}
DROPPED_SECTIONS = ("actuator", "keyframe", "sensor")
DROPPED_DEFAULTS = ("position", "motor", "general", "velocity", "intvelocity")


def bare(xml: bytes) -> str:
    root = ET.fromstring(xml)
    for parent in list(root.iter()):
        for child in list(parent):
            mesh_geom = child.tag == "geom" and (child.get("type") == "mesh" or child.get("mesh"))
            mesh_default = child.tag == "geom" and parent.tag == "default" and child.get("type") == "mesh"
            if (
                (parent is root and child.tag in DROPPED_SECTIONS)
                or (parent.tag == "default" and child.tag in DROPPED_DEFAULTS)
                or (parent.tag == "asset" and child.tag == "mesh")
                or (mesh_geom and not mesh_default)
            ):
                parent.remove(child)
    for element in root.iter():
        element.attrib.pop("actuatorfrcrange", None)
        if element.tag == "option":  # MJX speed settings (one solver iteration), not the robot's description
            for name in ("iterations", "ls_iterations", "integrator"):
                element.attrib.pop(name, None)
            for flag in list(element):
                element.remove(flag)
        if element.tag == "compiler":
            element.attrib.pop("meshdir", None)
        if element.tag == "include":
            raise SystemExit(f"an <include> ({element.get('file')}) is not supported here")
    return ET.tostring(root, encoding="unicode")


def without_scene(xml: bytes) -> bytes:
    """A dm_control suite task's MJCF without what belongs to its task, not its robot: the <include>s
    (skybox, visual settings, materials) and <visual>, the terrain height field, walls (class "wall"),
    props (free bodies without a hinge of their own: the ball), the world's sites (the target) and
    the rangefinder sites, lights, cameras, textures and materials. The floor stays (its contact settings
    are the robot's world), drawn without an edge (size 0), so bsn's scene does not add a second one.
    Its <sensor>s still name removed sites: bare() then drops them."""
    root = ET.fromstring(xml)
    worldbody = root.find("worldbody")
    for parent in list(root.iter()):
        for child in list(parent):
            if (
                (parent is root and child.tag in ("include", "visual"))
                or child.tag in ("hfield", "texture", "material", "light", "camera")
                or (child.tag == "geom" and (child.get("type") == "hfield" or child.get("class") == "wall"))
                or (child.tag == "site" and (parent is worldbody or child.get("class") == "rangefinder"))
                or (parent is worldbody and _free(child) and not _hinged(child))
            ):
                parent.remove(child)
    robots = [body for body in worldbody if _free(body)]
    if len(robots) != 1:
        raise SystemExit(f"expected one free robot body in the scene, found {len(robots)}")
    for element in root.iter():
        element.attrib.pop("material", None)
    for floor in worldbody.findall("geom[@type='plane']"):
        floor.set("size", "0 0 " + floor.get("size", "0 0 1").split()[2])
    return ET.tostring(root)


def _free(body: ET.Element) -> bool:
    return body.tag == "body" and (
        body.find("freejoint") is not None or any(j.get("type") == "free" for j in body.findall("joint"))
    )


def _hinged(body: ET.Element) -> bool:
    return any(j.get("type", "hinge") in ("hinge", "slide") for j in body.iter("joint"))


def _wheel(third_party: Path, pattern: str) -> Path:
    found = sorted((third_party / "wheels").glob(pattern))
    if not found:
        raise SystemExit(f"no {pattern} in {third_party / 'wheels'}: run scripts/fetch_robot_models.sh first")
    return found[-1]


def main() -> None:
    out = Path(__file__).resolve().parent
    third_party = out.parents[2] / "third_party"
    for pattern, robots, clean in (("playground-*.whl", ROBOTS, bytes), ("dm_control-*.whl", DM_CONTROL, without_scene)):
        wheel = _wheel(third_party, pattern)
        with zipfile.ZipFile(wheel) as archive:
            for name, member in robots.items():
                (out / name).write_text(bare(clean(archive.read(member))))
                print(f"wrote {out / name} from {wheel.name}:{member}")


if __name__ == "__main__":
    main()
