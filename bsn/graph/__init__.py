"""Step 3, the graph: a spec resolved against its robot model into a `StrategyGraph`
(`resolve`), structures derived from a robot's kinematic tree (`suggest`), and diagrams (`draw`).
Knows no torch."""

from bsn.graph.strategy import StrategyGraph, TacticNode

__all__ = ["StrategyGraph", "TacticNode"]
