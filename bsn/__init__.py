"""bsn: Bayesian Strategy Networks and the Bayesian Soft Actor-Critic.

Data flow: spec.yaml --load_spec--> Spec --resolve--> StrategyGraph --> actor --> trainer --> run dir.
"""

from bsn.errors import Problem, RobotModelError, SpecError
from bsn.graph.resolve import check, resolve, robot_for
from bsn.graph.strategy import StrategyGraph, TacticNode
from bsn.spec.models import Spec, load_spec
from bsn.version import __version__


def train(spec, **kwargs):
    """Train a spec (a Spec or a path) with BSAC; see bsn.training.trainer.train. Imports torch on first use."""
    from bsn.training.trainer import train as _train

    return _train(spec, **kwargs)


def resume(run_dir, **kwargs):
    """Continue a run exactly from its newest checkpoint; see bsn.training.trainer.resume."""
    from bsn.training.trainer import resume as _resume

    return _resume(run_dir, **kwargs)


__all__ = [
    "__version__",
    "Problem",
    "RobotModelError",
    "Spec",
    "SpecError",
    "StrategyGraph",
    "TacticNode",
    "check",
    "load_spec",
    "resolve",
    "resume",
    "robot_for",
    "train",
]
