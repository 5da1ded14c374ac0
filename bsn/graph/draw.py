"""Graphviz diagrams of a StrategyGraph, optionally beside the robot's kinematic tree.

Each tactic gets a colour; with `robot=True` every actuator in the body tree is
filled with the colour of the tactic that owns it, so a reader sees which limb
each sub-policy drives.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import graphviz

from bsn.errors import BsnError, UsageError
from bsn.graph.strategy import StrategyGraph


class DrawError(BsnError):
    """Graphviz could not draw the diagram (no `dot`, or it failed)."""


FORMATS = ("svg", "png", "pdf", "dot")

# Colour-blind-friendly light fills (Okabe-Ito and Tableau 10, lightened), cycled.
PALETTE = (
    "#8ecae6",
    "#ffb703",
    "#90be6d",
    "#f28482",
    "#cdb4db",
    "#f4a261",
    "#a8dadc",
    "#e9c46a",
    "#b5e48c",
    "#ffafcc",
    "#bde0fe",
    "#d4a373",
)


def tactic_colours(graph: StrategyGraph) -> dict[str, str]:
    return {node.name: PALETTE[i % len(PALETTE)] for i, node in enumerate(graph.nodes)}


def _q(name: str) -> str:
    """A DOT-safe node id."""
    return "".join(c if c.isalnum() else "_" for c in name)


def to_dot(graph: StrategyGraph, *, robot: bool = False) -> graphviz.Digraph:
    """The diagram as a graphviz.Digraph (its `.source` is the DOT text)."""
    colours = tactic_colours(graph)
    dot = graphviz.Digraph(graph.name, graph_attr={"rankdir": "TB", "fontname": "Helvetica", "compound": "true"})
    dot.attr("node", fontname="Helvetica", fontsize="11")
    dot.attr("edge", fontname="Helvetica", fontsize="9")
    with dot.subgraph(name="cluster_bsn") as bsn:
        bsn.attr(label=f"strategy network: {graph.name}", style="rounded", color="#888888")
        for node in graph.nodes:
            actuators = "<BR/>".join(_html(a) for a in node.actuator_names)
            label = f"<<B>{_html(node.name)}</B><BR/><FONT POINT-SIZE='9'>{actuators}</FONT>>"
            bsn.node(
                "t_" + _q(node.name), label=label, shape="box", style="rounded,filled", fillcolor=colours[node.name]
            )
        for node in graph.nodes:
            for parent in node.parents:
                bsn.edge("t_" + _q(parent), "t_" + _q(node.name))
    if robot:
        _add_robot(dot, graph, colours)
    return dot


def _html(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _add_robot(dot: graphviz.Digraph, graph: StrategyGraph, colours: dict[str, str]) -> None:
    model = graph.robot
    owner = graph.owner_of()
    with dot.subgraph(name="cluster_robot") as tree:
        tree.attr(label=f"robot: {model.source}", style="rounded", color="#888888")
        if not model.bodies:
            # No kinematic tree (a plain action space): list the actuators only.
            for a in model.actuators:
                tree.node(f"a{a.index}", label=a.label, shape="box", style="filled", fillcolor=colours[owner[a.index]])
            return
        for body in model.bodies:
            joints = ", ".join(body.joints)
            label = (
                f"<<B>{_html(body.name)}</B>"
                + (f"<BR/><FONT POINT-SIZE='9'>{_html(joints)}</FONT>" if joints else "")
                + ">"
            )
            tree.node("b_" + _q(body.name), label=label, shape="ellipse", style="filled", fillcolor="#eeeeee")
            if body.parent is not None:
                tree.edge("b_" + _q(body.parent), "b_" + _q(body.name))
        by_body: dict[str | None, list] = {}
        for a in model.actuators:
            by_body.setdefault(a.body, []).append(a)
        for body, actuators in by_body.items():
            # One table per body, a row per actuator filled with its tactic's colour, on the body's rank.
            rows = "".join(
                f'<TR><TD BGCOLOR="{colours[owner[a.index]]}">{_html(a.label)} [{a.index}] {_html(owner[a.index])}</TD></TR>'
                for a in actuators
            )
            node_id = "acts_" + _q(body or "none")
            with tree.subgraph() as rank:
                rank.attr(rank="same")
                label = f'<<TABLE BORDER="0" CELLBORDER="1" CELLSPACING="0" CELLPADDING="3">{rows}</TABLE>>'
                rank.node(node_id, label=label, shape="plaintext", fontsize="9")
                if body is not None:
                    rank.node("b_" + _q(body))
                    rank.edge("b_" + _q(body), node_id, style="dashed", arrowhead="none")


def draw(graph: StrategyGraph, out: str | Path, *, robot: bool = False) -> Path:
    """Write the diagram; the format comes from the file suffix (svg, png, pdf or dot)."""
    out = Path(out)
    fmt = out.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise UsageError(f"{out}: unsupported format {fmt!r}; use one of {', '.join(FORMATS)}")
    dot = to_dot(graph, robot=robot)
    out.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "dot":
        out.write_text(dot.source)
        return out
    try:
        data = dot.pipe(format=fmt)
    except graphviz.ExecutableNotFound:
        raise DrawError(
            "the Graphviz 'dot' program is not installed (Debian: apt-get install graphviz); write a .dot file instead"
        ) from None
    except (graphviz.CalledProcessError, subprocess.CalledProcessError) as exc:
        raise DrawError(f"dot failed: {exc}") from None
    out.write_bytes(data)
    return out
