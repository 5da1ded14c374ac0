"""Offscreen MuJoCo rendering of one episode, optionally with each body coloured by its tactic.

Headless machines render through EGL or OSMesa: set MUJOCO_GL before MuJoCo is imported
(`bsn eval` sets MUJOCO_GL=egl when it is unset). Without any GL, `RenderError` says so.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from bsn.errors import BsnError
from bsn.graph.draw import tactic_colours
from bsn.graph.strategy import StrategyGraph


class RenderError(BsnError):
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
    from bsn.extras import require

    require("imageio", *(["imageio_ffmpeg"] if Path(out).suffix.lower() != ".gif" else []), purpose=f"writing {out}")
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
    _write_video(out, frames, fps)
    return total


def _write_video(out: Path, frames: list[np.ndarray], fps: int) -> None:
    import imageio

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".gif":
        imageio.mimwrite(out, frames, duration=1000 / fps, loop=0)
    else:
        imageio.mimwrite(out, frames, fps=fps, macro_block_size=8)


def scene_for(spec):
    """The compiled MjModel behind a spec's robot (env or MJCF) and the pose to show it in: a bsn task's
    start pose (for walk with servos, the settled standing pose), else None (keyframe 0 or qpos0)."""
    if spec.robot.env is not None:
        from bsn.robots.gym_model import make_env

        env = make_env(spec.robot.env, spec.env_kwargs())
        model = getattr(env.unwrapped, "model", None)
        if model is None:
            raise RenderError(f"{spec.robot.env} has no MuJoCo model to render")
        built = getattr(env.unwrapped, "built", None)  # bsn's own task envs, registered as bsn/Walk-v0, ...
        return model, (built.start_qpos if built is not None else None)
    if spec.robot.task is not None or spec.robot.urdf is not None:  # the task's scene; a URDF through MuJoCo
        from bsn.tasks.model import build

        kind = "urdf" if spec.robot.urdf is not None else "mjcf"
        built = build(spec.resolve_path(spec.robot.urdf or spec.robot.mjcf), spec.robot.task, kind)
        return built.model, built.start_qpos
    from bsn.robots.mujoco_model import compile_mjcf

    return compile_mjcf(spec.resolve_path(spec.robot.mjcf)), None


def render_still(
    model, graph: StrategyGraph, width: int = 480, height: int = 480, qpos: np.ndarray | None = None
) -> np.ndarray:
    """One image of the robot in `qpos`, else its initial pose (keyframe 0 when there is one), bodies
    coloured by tactic."""
    import mujoco

    colour_by_tactic(model, graph)
    width, height = min(width, int(model.vis.global_.offwidth)), min(height, int(model.vis.global_.offheight))
    data = mujoco.MjData(model)
    if qpos is not None:
        data.qpos[:] = qpos
    elif model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:
        raise RenderError(
            f"cannot render offscreen ({type(exc).__name__}: {exc}); set MUJOCO_GL=egl or osmesa"
        ) from None
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = data.xpos[1:].mean(0)
    camera.distance = max(1.0, 2.2 * float(np.ptp(data.xpos[1:], axis=0).max()))
    camera.elevation, camera.azimuth = -20.0, 135.0
    renderer.update_scene(data, camera)
    image = renderer.render().copy()
    renderer.close()
    return image


def draw_with_render(graph: StrategyGraph, model, out: Path, qpos: np.ndarray | None = None) -> Path:
    """A PNG: the strategy network beside a still of the robot (in `qpos`, see render_still) coloured by
    the same tactics."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    from bsn.graph.draw import to_dot

    dag = mpimg.imread(io.BytesIO(to_dot(graph).pipe(format="png")), format="png")
    still = render_still(model, graph, qpos=qpos)
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 5.5), dpi=110, gridspec_kw={"width_ratios": [1, 1]})
    left.imshow(dag)
    right.imshow(still)
    for ax in (left, right):
        ax.axis("off")
    right.set_title("bodies coloured by the tactic that drives them", fontsize=9)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight", pad_inches=0.15)  # tight_layout alone clipped the still's title
    plt.close(fig)
    return out
