"""Read actuators and the body tree from a compiled MuJoCo model (MJCF or a Gymnasium env)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from bsn.errors import RobotModelError
from bsn.robots.model import Actuator, Body, RobotModel

_OBJ = mujoco.mjtObj
_TRN = mujoco.mjtTrn

# Which object type each transmission type points at (actuator_trnid[:, 0]).
_TRANSMISSION_TARGET = {
    int(_TRN.mjTRN_JOINT): ("joint", _OBJ.mjOBJ_JOINT),
    int(_TRN.mjTRN_JOINTINPARENT): ("joint", _OBJ.mjOBJ_JOINT),
    int(_TRN.mjTRN_SLIDERCRANK): ("slidercrank", _OBJ.mjOBJ_SITE),
    int(_TRN.mjTRN_TENDON): ("tendon", _OBJ.mjOBJ_TENDON),
    int(_TRN.mjTRN_SITE): ("site", _OBJ.mjOBJ_SITE),
    int(_TRN.mjTRN_BODY): ("body", _OBJ.mjOBJ_BODY),
}


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, index: int) -> str:
    return mujoco.mj_id2name(model, obj, index) or ""


def _common_ancestor(model: mujoco.MjModel, bodies: list[int]) -> int:
    """Deepest body that is an ancestor of (or equal to) every body given."""

    def chain(b: int) -> list[int]:
        out = [b]
        while b != 0:
            b = int(model.body_parentid[b])
            out.append(b)
        return out[::-1]  # world first

    chains = [chain(b) for b in bodies]
    common = 0
    for level in zip(*chains, strict=False):
        if len(set(level)) != 1:
            break
        common = level[0]
    return common


def _tendon_body(model: mujoco.MjModel, tendon: int) -> int:
    start, count = int(model.tendon_adr[tendon]), int(model.tendon_num[tendon])
    bodies = []
    for w in range(start, start + count):
        kind, obj = int(model.wrap_type[w]), int(model.wrap_objid[w])
        if kind == int(mujoco.mjtWrap.mjWRAP_JOINT):
            bodies.append(int(model.jnt_bodyid[obj]))
        elif kind == int(mujoco.mjtWrap.mjWRAP_SITE):
            bodies.append(int(model.site_bodyid[obj]))
    return _common_ancestor(model, bodies) if bodies else 0


def _actuator_body(model: mujoco.MjModel, kind: str, target: int) -> int:
    if kind == "joint":
        return int(model.jnt_bodyid[target])
    if kind in ("site", "slidercrank"):
        return int(model.site_bodyid[target])
    if kind == "tendon":
        return _tendon_body(model, target)
    return target  # body transmission


def robot_from_mjmodel(model: mujoco.MjModel, source: str, bounds: tuple | None = None) -> RobotModel:
    """Build a RobotModel. `bounds` (low, high arrays) overrides ctrlrange, e.g. an env's action space."""
    actuators = []
    for i in range(model.nu):
        kind, obj = _TRANSMISSION_TARGET.get(int(model.actuator_trntype[i]), ("", None))
        target_id = int(model.actuator_trnid[i, 0])
        target = _name(model, obj, target_id) if obj is not None and target_id >= 0 else ""
        body_id = _actuator_body(model, kind, target_id) if obj is not None and target_id >= 0 else 0
        if bounds is not None:
            low, high = float(bounds[0][i]), float(bounds[1][i])
        elif model.actuator_ctrllimited[i]:
            low, high = (float(v) for v in model.actuator_ctrlrange[i])
        else:
            low, high = -np.inf, np.inf
        actuators.append(
            Actuator(
                index=i,
                name=_name(model, _OBJ.mjOBJ_ACTUATOR, i),
                target=target,
                target_kind=kind,
                body=_name(model, _OBJ.mjOBJ_BODY, body_id) or f"body{body_id}",
                low=low,
                high=high,
            )
        )
    bodies = []
    for b in range(model.nbody):
        joints = tuple(
            _name(model, _OBJ.mjOBJ_JOINT, j) or f"joint{j}" for j in range(model.njnt) if int(model.jnt_bodyid[j]) == b
        )
        parent = (
            None
            if b == 0
            else (_name(model, _OBJ.mjOBJ_BODY, int(model.body_parentid[b])) or f"body{int(model.body_parentid[b])}")
        )
        bodies.append(Body(_name(model, _OBJ.mjOBJ_BODY, b) or f"body{b}", parent, joints))
    return RobotModel(source=source, actuators=actuators, bodies=bodies)


def _strip_file_assets(spec: mujoco.MjSpec) -> int:
    """Replace file-backed geometry by placeholders and drop file-backed textures; return the count.

    Structure (bodies, joints, actuators) does not depend on meshes, and robot packages
    such as mujoco_playground ship their MJCFs without the mesh files. Geoms keep their
    names (contact pairs and sensors refer to them) but become small spheres or planes.
    """
    removed = 0
    for geom in spec.geoms:
        if geom.type in (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_SDF):
            geom.type, geom.meshname = mujoco.mjtGeom.mjGEOM_SPHERE, ""
            geom.size = [0.01, 0, 0]
            removed += 1
        elif geom.type == mujoco.mjtGeom.mjGEOM_HFIELD:
            geom.type, geom.hfieldname = mujoco.mjtGeom.mjGEOM_PLANE, ""
            geom.size = [0, 0, 1]
            removed += 1
    for collection in (spec.meshes, spec.skins, spec.hfields):
        for item in list(collection):
            spec.delete(item)
            removed += 1
    dropped = set()
    for texture in list(spec.textures):
        if texture.file or any(texture.cubefiles):
            dropped.add(texture.name)
            spec.delete(texture)
            removed += 1
    for material in spec.materials:  # materials may not point at a deleted texture
        material.textures = ["" if t in dropped else t for t in material.textures]
    return removed


def compile_mjcf(path: str | Path, strip_missing_assets: bool = True) -> mujoco.MjModel:
    """Compile an MJCF. If an asset file is missing, retry with file assets stripped."""
    path = Path(path)
    if not path.is_file():
        raise RobotModelError(f"{path}: MJCF file not found")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:  # mujoco raises ValueError with the XML error text
        first = str(exc).strip()
    if strip_missing_assets and "Error opening file" in first:
        try:
            spec = mujoco.MjSpec.from_file(str(path))
            _strip_file_assets(spec)
            return spec.compile()
        except Exception as exc:
            raise RobotModelError(f"{path}: cannot load MJCF: {str(exc).strip()}") from None
    raise RobotModelError(f"{path}: cannot load MJCF: {first}")


def stripped_copy(path: str | Path) -> Path:
    """An MJCF equivalent to `path` with file assets replaced (see _strip_file_assets), written once
    to a cache file, for code that needs a file, such as Gymnasium's `xml_file`."""
    import hashlib
    import tempfile

    path = Path(path).resolve()
    key = hashlib.sha1(f"{path}:{path.stat().st_mtime_ns}".encode()).hexdigest()[:16]
    out = Path(tempfile.gettempdir()) / "bsn-stripped" / f"{path.stem}-{key}.xml"
    if not out.exists():
        spec = mujoco.MjSpec.from_file(str(path))
        _strip_file_assets(spec)
        spec.compile()  # fail here, with MuJoCo's message, rather than inside the env
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".tmp")
        tmp.write_text(spec.to_xml())
        tmp.replace(out)
    return out


def load_mjcf(path: str | Path) -> RobotModel:
    """Compile an MJCF file; parse errors come back as RobotModelError naming the file."""
    return robot_from_mjmodel(compile_mjcf(path), str(path))
