"""bsn: Bayesian Strategy Networks and the Bayesian Soft Actor-Critic.

Data flow: spec.yaml --load_spec--> Spec --resolve--> StrategyGraph --> actor --> trainer --> run dir.
"""

from bsn.errors import Problem, RobotModelError, SpecError
from bsn.graph import StrategyGraph, TacticNode
from bsn.resolve import check, resolve, robot_for
from bsn.spec import Spec, load_spec

__version__ = "0.1.0"

__all__ = [
    "Problem",
    "RobotModelError",
    "Spec",
    "SpecError",
    "StrategyGraph",
    "TacticNode",
    "check",
    "load_spec",
    "resolve",
    "robot_for",
]
