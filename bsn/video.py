"""Offscreen MuJoCo rendering of one episode, optionally with each body coloured by its tactic.

Headless machines render through EGL or OSMesa: set MUJOCO_GL before MuJoCo is imported
(`bsn eval` sets MUJOCO_GL=egl when it is unset). Without any GL, `RenderError` says so.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from bsn.draw import tactic_colours
from bsn.graph import StrategyGraph


class RenderError(Exception):
    pass


def _rgba(hex_colour: str) -> np.ndarray:
    h = hex_colour.lstrip("#")
    return np.array([int(h[i : i + 2], 16) / 255 for i in (0, 2, 4)] + [1.0])


def body_tactics(model, graph: StrategyGraph) -> dict[int, str]:
    """Body id -> tactic: the body an actuator moves, and its descendants that no other tactic moves."""
    import mujoco

    owner: dict[int, str] = {}
    for node in graph.nodes:
        for i in node.action_indices:
            body = graph.robot.actuators[i].body
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body) if body else -1
            if bid > 0:
                owner.setdefault(bid, node.name)
    for b in range(1, model.nbody):  # bodies are numbered parents first
        parent = int(model.body_parentid[b])
        if b not in owner and parent in owner:
            owner[b] = owner[parent]
    return owner


def colour_by_tactic(model, graph: StrategyGraph) -> dict[str, str]:
    """Recolour the geoms of `model` in place; returns tactic -> colour (the diagram's colours)."""
    colours = tactic_colours(graph)
    owner = body_tactics(model, graph)
    for g in range(model.ngeom):
        tactic = owner.get(int(model.geom_bodyid[g]))
        if tactic is not None:
            model.geom_matid[g] = -1  # a material would override the colour
            model.geom_rgba[g] = _rgba(colours[tactic])
    return colours


def record_episode(
    env,
    policy: Callable[[np.ndarray], np.ndarray],
    seed: int,
    out: Path,
    *,
    graph: StrategyGraph | None = None,
    width: int = 480,
    height: int = 360,
    fps: int | None = None,
) -> float:
    """Run one episode, writing every frame to `out` (mp4 or gif). Returns the episode's return."""
    import mujoco

    model, data = getattr(env.unwrapped, "model", None), getattr(env.unwrapped, "data", None)
    if model is None or data is None:
        raise RenderError("video needs a MuJoCo environment")
    if graph is not None:
        colour_by_tactic(model, graph)
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:  # no GL context of any kind
        raise RenderError(
            f"cannot render offscreen ({type(exc).__name__}: {exc}); set MUJOCO_GL=egl (Debian: libegl1) "
            "or MUJOCO_GL=osmesa (libosmesa6)"
        ) from None
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = 1
    camera.elevation, camera.azimuth = -15.0, 90.0
    frames, total = [], 0.0
    obs, _ = env.reset(seed=seed)
    # Frame the robot, not the floor plane (model.stat.extent counts the plane).
    size = float(np.ptp(data.xpos[1:], axis=0).max()) if model.nbody > 2 else 1.0
    camera.distance = max(2.0, 3.0 * size)
    done = False
    while not done:
        renderer.update_scene(data, camera)
        frames.append(renderer.render().copy())
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total += float(reward)
        done = terminated or truncated
    renderer.close()
    fps = fps or int(round(1.0 / env.unwrapped.dt))
    try:
        _write_video(out, frames, fps)
    except ImportError as exc:
        raise RenderError(f"writing {out} needs imageio and imageio-ffmpeg ({exc})") from None
    return total


def _write_video(out: Path, frames: list[np.ndarray], fps: int) -> None:
    import imageio

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".gif":
        imageio.mimwrite(out, frames, duration=1000 / fps, loop=0)
    else:
        imageio.mimwrite(out, frames, fps=fps, macro_block_size=8)
