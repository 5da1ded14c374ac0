"""What bsn needs to know about a robot, independent of the file format it came from."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Actuator:
    """One entry of the action vector."""

    index: int
    name: str  # the actuator's own name; "" when the model gives none
    target: str  # name of the joint/tendon/site/body it drives; "" when unknown
    target_kind: str  # "joint", "tendon", "site", "body", "slidercrank" or "" (action space only)
    body: str | None  # body (link) it moves, for diagrams and suggest
    low: float
    high: float

    @property
    def label(self) -> str:
        """The most helpful name to show a person."""
        return self.name or self.target or f"action[{self.index}]"

    @property
    def names(self) -> tuple[str, ...]:
        """Every name this actuator can be selected by."""
        return tuple(dict.fromkeys(n for n in (self.name, self.target) if n))


@dataclass(frozen=True)
class Body:
    """A rigid body (MJCF) or link (URDF) of the kinematic tree."""

    name: str
    parent: str | None
    joints: tuple[str, ...] = ()


@dataclass
class RobotModel:
    """Actuators in action-vector order, plus the kinematic tree when one is known."""

    source: str  # what it was read from, for messages
    actuators: list[Actuator]
    bodies: list[Body] = field(default_factory=list)

    @property
    def num_actuators(self) -> int:
        return len(self.actuators)

    def all_names(self) -> list[str]:
        return sorted({n for a in self.actuators for n in a.names})
