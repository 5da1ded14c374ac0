"""StrategyGraph: a resolved BSN, the DAG of tactics with their action slices.

Built by `bsn.graph.resolve` from a spec and a robot model; read by the actor, the
trainer and the diagrams. It knows nothing of torch or training.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np

from bsn.robots.model import RobotModel


@dataclass(frozen=True)
class TacticNode:
    """One sub-policy: which actions it outputs and which actions it conditions on."""

    name: str
    action_indices: tuple[int, ...]  # positions in the env's action vector, ascending (model order)
    actuator_names: tuple[str, ...]  # labels of those actuators, same order
    parents: tuple[str, ...]  # in the order the spec lists them
    hidden: tuple[int, ...]
    activation: str

    @property
    def action_dim(self) -> int:
        return len(self.action_indices)


class StrategyGraph:
    """A validated DAG of tactics covering every actuator exactly once."""

    def __init__(self, name: str, nodes: list[TacticNode], robot: RobotModel, conditioning: str = "parents"):
        self.name = name
        self.robot = robot
        self.conditioning = conditioning
        self._nodes = {n.name: n for n in nodes}
        self._spec_rank = {n.name: i for i, n in enumerate(nodes)}
        self.dag = nx.DiGraph()
        for n in nodes:
            self.dag.add_node(n.name)
        for n in nodes:
            for p in n.parents:
                self.dag.add_edge(p, n.name)
        if not nx.is_directed_acyclic_graph(self.dag):
            raise ValueError("strategy graph has a cycle")
        # Ties broken by spec order, so the order is deterministic and readable.
        self.order: list[str] = list(nx.lexicographical_topological_sort(self.dag, key=self._spec_rank.get))
        depth: dict[str, int] = {}
        for name in self.order:
            depth[name] = 1 + max((depth[p] for p in self._nodes[name].parents), default=-1)
        self.levels: list[list[str]] = [
            [n for n in self.order if depth[n] == d] for d in range(max(depth.values()) + 1)
        ]
        covered = sorted(i for n in nodes for i in n.action_indices)
        if covered != list(range(robot.num_actuators)):
            raise ValueError("tactics must cover every actuator exactly once")

    # -- nodes -----------------------------------------------------------------
    @property
    def nodes(self) -> list[TacticNode]:
        """Nodes in topological order."""
        return [self._nodes[n] for n in self.order]

    def node(self, name: str) -> TacticNode:
        return self._nodes[name]

    def __len__(self) -> int:
        return len(self._nodes)

    @property
    def roots(self) -> list[str]:
        return [n for n in self.order if not self._nodes[n].parents]

    @property
    def depth(self) -> int:
        """Number of topological levels: the sequential steps of one forward pass."""
        return len(self.levels)

    def conditioning_inputs(self, name: str) -> list[str]:
        """Tactics whose actions node `name` sees, in topological order."""
        if self.conditioning == "ancestors":
            seen = nx.ancestors(self.dag, name)
        else:
            seen = set(self._nodes[name].parents)
        return [n for n in self.order if n in seen]

    def conditioning_dim(self, name: str) -> int:
        return sum(self._nodes[p].action_dim for p in self.conditioning_inputs(name))

    # -- actions ---------------------------------------------------------------
    @property
    def action_dim(self) -> int:
        return self.robot.num_actuators

    @property
    def action_low(self) -> np.ndarray:
        return np.array([a.low for a in self.robot.actuators], dtype=np.float64)

    @property
    def action_high(self) -> np.ndarray:
        return np.array([a.high for a in self.robot.actuators], dtype=np.float64)

    def owner_of(self) -> dict[int, str]:
        """Action index -> name of the tactic that outputs it."""
        return {i: n.name for n in self._nodes.values() for i in n.action_indices}

    def summary(self) -> str:
        lines = [
            f"{self.name}: {len(self)} tactics, {self.action_dim} actuators, "
            f"roots: {', '.join(self.roots)}, depth {self.depth}"
        ]
        for node in self.nodes:
            parents = f" <- {', '.join(node.parents)}" if node.parents else " (root)"
            lines.append(f"  {node.name} [{node.action_dim}]: {', '.join(node.actuator_names)}{parents}")
        lines.append("  levels: " + " | ".join(", ".join(level) for level in self.levels))
        return "\n".join(lines)
