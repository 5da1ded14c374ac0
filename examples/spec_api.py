"""Use bsn from Python: load a spec, resolve it against its robot, print its levels, draw it.

python examples/spec_api.py specs/walker2d_5p.yaml
"""

import sys
from pathlib import Path

import bsn
from bsn.graph.draw import draw

spec_path = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parent.parent / "specs" / "walker2d_5p.yaml")
spec = bsn.load_spec(spec_path)  # schema-checked; raises bsn.SpecError with FILE:LINE:COL problems
graph = bsn.resolve(spec)  # checked against the real MuJoCo model -> StrategyGraph

for depth, level in enumerate(graph.levels):
    for name in level:
        node = graph.node(name)
        print(f"level {depth}: {name:12s} actions {list(node.action_indices)} sees {graph.conditioning_inputs(name)}")
print("action bounds:", graph.action_low.tolist(), graph.action_high.tolist())
print("wrote", draw(graph, Path("out") / f"{spec.name}.svg", robot=True))
