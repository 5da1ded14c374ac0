"""Task parameters for robots given as model files: `robot: {urdf: a1.urdf, task: walk}`.

A task turns an MJCF or URDF robot into a Gymnasium environment (`bsn.tasks` builds it
with MuJoCo). These are only the spec-level settings and their defaults, so the spec
layer stays free of MuJoCo; what each one does is implemented in bsn/tasks/walk.py and
bsn/tasks/reach.py.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Discriminator, Field, PositiveInt, Tag, model_validator

from bsn.spec.numbers import Number

TASK_NAMES = ("walk", "reach")


class _TaskParams(BaseModel):
    """Settings every task has: how the simulation steps, what an action costs, how episodes start."""

    model_config = ConfigDict(extra="forbid", validate_default=True)

    name: str = Field(description="The task: walk or reach.")
    control_dt: Number = Field(
        0.02,
        gt=0,
        le=1,
        description="Seconds of simulated time per environment step; frame_skip is control_dt over the "
        "MuJoCo timestep, rounded (at least 1).",
    )
    timestep: Number | None = Field(
        None,
        ge=1e-4,
        le=0.05,
        description="MuJoCo timestep in seconds, 1e-4 to 0.05 (default: the model's; 0.002 for a URDF).",
    )
    ctrl_cost_weight: Number = Field(
        0.1,
        ge=0,
        description="Weight of the control cost: the sum of squared actions, each scaled to [-1, 1] over its "
        "actuator's control range.",
    )
    reset_noise: Number = Field(
        0.1, ge=0, description="Each joint angle starts uniformly within +-reset_noise of the start pose."
    )
    default_effort: Number = Field(
        10.0,
        gt=0,
        description="Peak torque (N m) or force (N) of the motor bsn adds to a joint that states no effort "
        "limit (URDF <limit effort>, MJCF actuatorfrcrange). Only used when the model has no actuators.",
    )
    self_collision: bool = Field(
        False,
        description="URDF only: let the robot's links collide with each other (off by default, as in "
        "pybullet and Gymnasium's Ant; parent and child links never collide). An MJCF keeps its own "
        "contype/conaffinity.",
    )


class WalkTask(_TaskParams):
    """Move the base forward (+x) while staying upright; modelled on Gymnasium's Ant-v5."""

    name: Literal["walk"] = "walk"
    control_dt: Number = Field(
        0.05,
        gt=0,
        le=1,
        description="Seconds of simulated time per environment step, 0.05 as in Ant-v5; frame_skip is "
        "control_dt over the MuJoCo timestep, rounded (at least 1).",
    )
    ctrl_cost_weight: Number = Field(
        0.05,
        ge=0,
        description="Weight of the control cost: the sum of squared actions, each scaled to [-1, 1] over its "
        "actuator's control range. 0.05 as in Gymnasium's tutorial for a quadruped in Ant-v5 (Ant's own 0.5 "
        "would cost a 12-motor robot more than the healthy reward).",
    )
    forward_weight: Number | None = Field(
        None,
        description="Reward per m/s of the base's forward (+x) velocity. Default: with actuation position, 1 over "
        "the standing height (reward per standing height per second, so robots of any size are paid alike for "
        "walking at their own scale: Go1, 0.37 m, 2.7; at 1 per m/s Go1 learnt to stand, not walk); otherwise 1, "
        "as Ant-v5.",
    )
    target_speed: Number | None = Field(
        None,
        gt=0,
        description="m/s. When given, the forward term pays forward_weight x a band instead of the velocity itself, "
        "as A Walk in the Park's run task: 1 for a forward velocity between target_speed and twice it, falling "
        "linearly to 0 at 2 x target_speed outside that band (so standing still earns half); forward_weight then "
        "defaults to 1. The band only: the velocity is the base's world +x velocity (not A Walk in the Park's body-"
        "frame speed x cos(pitch)), there is no yaw-rate penalty, and healthy_reward still pays unless set to 0 "
        "(A Walk in the Park has none). Default: none, the velocity itself (Ant-v5's).",
    )
    air_time_weight: Number = Field(
        0.0,
        ge=0,
        description="Reward per second of a foot's swing, paid when it lands (legged_gym's feet air time): weight x "
        "(seconds in the air, at most air_time[1], minus air_time[0]), so steps longer than air_time[0] pay and "
        "shuffles cost a little. The feet are `feet`; a foot is down when any of its geoms touches something "
        "that is not the robot (no force threshold); the step it lands counts, as in legged_gym. Default 0: off.",
    )
    air_time: tuple[Annotated[Number, Field(ge=0)], Annotated[Number, Field(gt=0)]] = Field(
        (0.1, 0.5),
        description="[threshold, cap] in seconds for air_time_weight: a landing pays for the swing beyond the "
        "threshold, counted up to the cap (a foot held up for long pays no more).",
    )
    feet: list[Annotated[str, Field(min_length=1)]] | None = Field(
        None,
        min_length=1,
        description="The bodies that are feet, for air_time_weight: names or regular expressions matching whole "
        "names (e.g. ['.*_foot']), each matching at least one body below the base; a foot is the body with its "
        "subtree's collision geoms. Default: every body at the end of a chain below the base that has a "
        "collision geom (Go1's calf bodies hold its feet; a humanoid's hands count too, so name its feet).",
    )
    healthy_reward: Number = Field(1.0, description="Reward for every step the robot is healthy.")
    healthy_z: tuple[Annotated[Number, Field(ge=0)], Annotated[Number, Field(ge=0)]] | None = Field(
        None,
        description="Healthy range [low, high] of the base's height above the floor, in metres (default: "
        "0.5 to 2 times the standing height, the base's height in the start pose).",
    )
    min_upright: Number = Field(
        0.0,
        ge=-1,
        le=1,
        description="The robot has flipped over when the cosine of the base's tilt from its start "
        "orientation falls below this (0: tilted more than 90 degrees).",
    )
    terminate_when_unhealthy: bool = Field(True, description="End the episode when the robot is not healthy.")
    base: str | None = Field(
        None,
        description="The floating body (default: the root link of a URDF, the body with the free joint or "
        "the top body of an MJCF). bsn gives it a free joint when it has none.",
    )
    max_episode_steps: PositiveInt = Field(1000, description="Steps before an episode is truncated.")
    actuation: Literal["position", "torque"] | None = Field(
        None,
        description="How bsn drives a model that has no actuators of its own. 'position' (the default there, as "
        "legged_gym, Isaac Lab and MuJoCo Playground do): each action sets a joint's target, default pose + "
        "action_scale * action, tracked by a PD servo (stiffness, damping), its torque limited by the joint's "
        "effort limit where the file gives one; every episode starts from a standing pose found by settling under "
        "that hold. 'torque': a motor per joint, gear = the effort limit or default_effort (Ant-v5's layout). "
        "A model with its own actuators keeps them; setting this for one is an error.",
    )
    action_scale: Number = Field(
        0.25, gt=0, le=3.2, description="position: radians (metres for a slide joint) of target per unit of action."
    )
    stiffness: Number | None = Field(
        None,
        gt=0,
        description="position: the servos' kp in N m/rad (default: 2 x the robot's weight x its standing "
        "height, per radian: about 90 for a 12.7 kg Go1 standing 0.36 m tall, 650 for a 50 kg Spot).",
    )
    damping: Number | None = Field(
        None, ge=0, description="position: the servos' kv in N m s/rad (default: stiffness x 0.02 s)."
    )
    default_pose: dict[str, Number] | None = Field(
        None,
        description="position: joint name -> angle (rad) of the standing pose the targets centre on (default: "
        "keyframe 0 where the model has one, else the zero pose clipped into every joint's range); joints not "
        "named take the default's value. The pose is settled on the floor and checked to stand.",
    )
    gait: Literal["none", "trot"] = Field(
        "none",
        description="'trot' (actuation position only): a trot generator moves the servos' set points as well, "
        "lifting each foot by gait_lift x the standing height for half of every gait_period, the diagonal pairs "
        "(a biped's two feet) in turn, and the policy's actions add to it (Iscen et al. 2018's policy-modulated "
        "trajectory generator; ANYmal's foot-height generator, Lee et al. 2020); the observation gains the "
        "cycle's clock, sin and cos of 2 pi t / gait_period. The lift's joint angles are solved by inverse "
        "kinematics from the standing pose (bsn/tasks/gait.py). Default 'none'.",
    )
    gait_period: Number = Field(0.5, gt=0, le=5, description="trot: seconds per gait cycle (Go1 trots at about 2 Hz).")
    gait_lift: Number = Field(
        0.15,
        ge=0,
        le=1,
        description="trot: each foot's lift at the top of its swing, as a fraction of the standing height.",
    )
    gait_stride: Number = Field(
        0.0,
        ge=0,
        le=1,
        description="trot: how far each foot travels front to back in a cycle, as a fraction of the standing "
        "height: forward in the air, back on the floor, so that the generator walks by itself (PMTG's open-loop "
        "gait). Default 0: the feet step in place and moving forward is the policy's to learn.",
    )

    @model_validator(mode="after")
    def _check(self) -> WalkTask:
        if self.healthy_z is not None and not self.healthy_z[0] < self.healthy_z[1]:
            raise ValueError(f"healthy_z must be [low, high] with low < high (got {list(self.healthy_z)})")
        if not self.air_time[0] < self.air_time[1]:
            raise ValueError(f"air_time must be [threshold, cap] with threshold < cap (got {list(self.air_time)})")
        return self


class ReachTask(_TaskParams):
    """Bring the end effector to a random reachable target; the base is fixed."""

    name: Literal["reach"] = "reach"
    end_effector: str | None = Field(
        None, description="Body that must reach the target (default: the last body of the longest chain)."
    )
    end_effector_offset: tuple[Number, Number, Number] = Field(
        (0.0, 0.0, 0.0), description="The reaching point in the end effector's frame (metres)."
    )
    distance_weight: Number = Field(1.0, ge=0, description="Cost per metre between the end effector and the target.")
    success_radius: Number = Field(
        0.05, gt=0, description="Distance (m) counted as reached in info['is_success']; the reward ignores it."
    )
    gravity_compensation: bool = Field(
        True, description="Cancel gravity on the arm's bodies, as an arm's controller usually does."
    )
    max_episode_steps: PositiveInt = Field(100, description="Steps before an episode is truncated.")


def _task_tag(value: Any) -> str | None:
    if isinstance(value, str):
        return "by_name"
    if isinstance(value, dict):
        return value.get("name")
    return getattr(value, "name", None)


# `task: walk` or `task: {name: walk, forward_weight: 2}`: the name picks the parameter model,
# so a mistyped key is reported against that task's keys only.
TaskSpec = Annotated[
    Annotated[Literal["walk", "reach"], Tag("by_name")]
    | Annotated[WalkTask, Tag("walk")]
    | Annotated[ReachTask, Tag("reach")],
    Discriminator(
        _task_tag,
        custom_error_type="unknown_task",
        custom_error_message="unknown task; use 'walk' or 'reach', or a mapping with name: walk|reach",
    ),
]

TASK_MODELS: dict[str, type[_TaskParams]] = {"walk": WalkTask, "reach": ReachTask}


def task_params(task: str | dict | _TaskParams) -> WalkTask | ReachTask:
    """The parameter model of a task given by name, mapping or model (raises pydantic.ValidationError)."""
    if isinstance(task, _TaskParams):
        return task
    if isinstance(task, str):
        task = {"name": task}
    name = task.get("name")
    if name not in TASK_MODELS:
        raise ValueError(f"unknown task {name!r}; use one of {', '.join(TASK_NAMES)}")
    return TASK_MODELS[name].model_validate(task)
