"""Suggest a BSN spec from a robot's kinematic tree.

The method, deterministic and documented in the README:
1. Every actuator is mapped through its transmission to the body it moves
   (bsn.robots: joint -> its body, tendon -> the common ancestor of the bodies it
   spans, site/slider-crank -> the site's body, body -> itself).
2. Groups: one per body that carries actuators (`per="body"`), one per actuator
   (`per="actuator"`; actuators on one body form a chain in model order), or one per
   limb (`per="limb"`: body groups merged down every unbranched chain).
3. Edges follow the body tree: a group's parent is the group of its nearest actuated
   ancestor body. Groups with no actuated ancestor are root-level; `roots` decides:
   "separate" keeps them as roots; "merge" makes them one node; "attach" (the
   default) makes a hub of the root-level group whose subtree holds the most
   actuators and hangs the others from it (Humanoid: the abdomen, with the arms
   attached, as in the paper); groups tied for the most are merged into the hub
   first (Walker2d's two hips, a quadruped's four hips), unless none of them has
   children, in which case they stay separate roots (merging would leave one node).
4. `nodes=N` merges groups along tree edges until N remain: always the edge whose
   merged group owns the fewest actuators, ties to the edge nearest the root, then to
   the lowest body index. The merged group keeps the parent's name.
5. `structure` "tree" keeps the morphology; "chain" links the groups one after the
   other in depth-first body order; "star" makes the first group the parent of all others.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from bsn.errors import BsnError
from bsn.robots import RobotModel
from bsn.robots.model import Actuator
from bsn.spec.tasks import TASK_NAMES, task_params

SCHEMA_FILE = Path(__file__).resolve().parents[2] / "specs" / "bsn-spec.schema.json"
PER = ("actuator", "body", "limb")
ROOTS = ("attach", "merge", "separate")
STRUCTURES = ("tree", "chain", "star")


class SuggestError(BsnError, ValueError):
    pass


@dataclass
class _Group:
    name: str
    body: str | None  # the body that places the group in the tree (its top body)
    actuators: list[int]
    parent: _Group | None = None
    reason: str = ""  # why the edge to `parent` exists
    bodies: list[str] = field(default_factory=list)


def _identifier(text: str) -> str:
    name = re.sub(r"\W+", "_", text).strip("_") or "tactic"
    return name if not name[0].isdigit() else f"t_{name}"


class _Tree:
    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.parent = {b.name: b.parent for b in robot.bodies}
        self.index = {b.name: i for i, b in enumerate(robot.bodies)}

    def depth(self, body: str | None) -> int:
        d = 0
        while body is not None and self.parent.get(body) is not None:
            body, d = self.parent[body], d + 1
        return d

    def ancestors(self, body: str | None):
        body = self.parent.get(body) if body is not None else None
        while body is not None:
            yield body
            body = self.parent.get(body)


def _initial_groups(robot: RobotModel, tree: _Tree, per: str) -> list[_Group]:
    by_body: dict[str | None, list[Actuator]] = {}
    for a in robot.actuators:
        by_body.setdefault(a.body, []).append(a)
    groups: list[_Group] = []
    last_of_body: dict[str | None, _Group] = {}
    bodies = sorted(by_body, key=lambda b: tree.index.get(b, -1))
    for body in bodies:
        acts = by_body[body]
        if per == "actuator":
            prev = None
            for a in acts:
                g = _Group(_identifier(a.label), body, [a.index], bodies=[body] if body else [])
                if prev is not None:
                    g.parent, g.reason = (
                        prev,
                        f"both drive body {body}; actuators on one body form a chain in model order",
                    )
                groups.append(g)
                prev = g
            last_of_body[body] = prev
        else:
            g = _Group(_identifier(body or "actions"), body, [a.index for a in acts], bodies=[body] if body else [])
            groups.append(g)
            last_of_body[body] = g
    # Tree edges: the first group of each body hangs from its nearest actuated ancestor.
    for g in groups:
        if g.parent is not None:
            continue
        for anc in tree.ancestors(g.body):
            if anc in last_of_body:
                g.parent = last_of_body[anc]
                g.reason = f"body {g.body} hangs from body {anc} in the kinematic tree"
                break
    return groups


def _merge(groups: list[_Group], child: _Group, parent: _Group, why: str) -> None:
    parent.actuators = sorted(parent.actuators + child.actuators)
    parent.bodies += [b for b in child.bodies if b not in parent.bodies]
    for g in groups:
        if g.parent is child:
            g.parent = parent
            if not g.reason.startswith("body"):
                g.reason = why
    groups.remove(child)


def _children(groups: list[_Group], g: _Group) -> list[_Group]:
    return [c for c in groups if c.parent is g]


def _subtree_size(groups: list[_Group], g: _Group) -> int:
    """Actuators in g's subtree (iteratively: a 2,000-link chain must not exhaust Python's stack)."""
    kids = _children_map(groups)
    total, stack = 0, [g]
    while stack:
        node = stack.pop()
        total += len(node.actuators)
        stack.extend(kids.get(id(node), []))
    return total


def _children_map(groups: list[_Group]) -> dict[int, list[_Group]]:
    kids: dict[int, list[_Group]] = {}
    for c in groups:
        if c.parent is not None:
            kids.setdefault(id(c.parent), []).append(c)
    return kids


def _handle_roots(groups: list[_Group], tree: _Tree, roots: str) -> None:
    root_groups = [g for g in groups if g.parent is None]
    if len(root_groups) < 2 or roots == "separate":
        return
    if roots == "merge":
        hubs = root_groups
    else:  # attach: the hub is the root-level group whose subtree holds most actuators; ties merge
        sizes = {id(g): _subtree_size(groups, g) for g in root_groups}
        largest = max(sizes.values())
        hubs = [g for g in root_groups if sizes[id(g)] == largest]
        if len(hubs) > 1 and not any(_children(groups, g) for g in hubs):
            return  # tied single-segment limbs (dm_control's quadruped): merging would erase all structure
    hub = hubs[0]
    for g in hubs[1:]:
        _merge(groups, g, hub, "")
    if len(hubs) > 1:
        hub.name = _identifier("_".join(hub.bodies)) if len(hub.bodies) == 2 else "hub"
    for g in root_groups:
        if g not in hubs:
            g.parent = hub
            g.reason = f"root-level limb (no actuated ancestor) attached to the hub {hub.name} (roots: attach)"


def _merge_limbs(groups: list[_Group]) -> None:
    changed = True
    while changed:
        changed = False
        for g in list(groups):
            kids = _children(groups, g)
            if len(kids) == 1:
                _merge(groups, kids[0], g, "")
                changed = True
                break


def _depth_in_groups(g: _Group) -> int:
    d = 0
    while g.parent is not None:
        g, d = g.parent, d + 1
    return d


def _reduce_to(groups: list[_Group], n: int, tree: _Tree) -> None:
    if n < 1:
        raise SuggestError("--nodes must be at least 1")
    if n > len(groups):
        raise SuggestError(
            f"--nodes {n}: the chosen granularity gives only {len(groups)} groups; use --per actuator for more"
        )
    while len(groups) > n:
        edges = [(c.parent, c) for c in groups if c.parent is not None]
        if edges:
            parent, child = min(
                edges,
                key=lambda e: (
                    len(e[0].actuators) + len(e[1].actuators),
                    _depth_in_groups(e[0]),
                    tree.index.get(e[0].body, -1),
                    tree.index.get(e[1].body, -1),
                ),
            )
            _merge(groups, child, parent, "")
        else:  # only separate roots remain: merge the two smallest
            a, b = sorted(groups, key=lambda g: (len(g.actuators), g.actuators[0]))[:2]
            _merge(groups, b, a, "")


def _dfs_order(groups: list[_Group]) -> list[_Group]:
    """Pre-order, children by first actuator, with an explicit stack (no recursion limit)."""
    kids = _children_map(groups)
    out: list[_Group] = []
    stack = sorted((g for g in groups if g.parent is None), key=lambda g: g.actuators[0], reverse=True)
    while stack:
        g = stack.pop()
        out.append(g)
        stack.extend(sorted(kids.get(id(g), []), key=lambda c: c.actuators[0], reverse=True))
    return out


def _restructure(groups: list[_Group], structure: str) -> list[_Group]:
    ordered = _dfs_order(groups)
    if structure == "chain":
        for prev, g in zip(ordered, ordered[1:], strict=False):
            g.parent, g.reason = prev, "structure: chain (each tactic conditions on the previous one)"
        ordered[0].parent = None
    elif structure == "star":
        for g in ordered[1:]:
            g.parent, g.reason = ordered[0], "structure: star (every tactic conditions on the hub)"
        ordered[0].parent = None
    return ordered


def suggest_groups(
    robot: RobotModel, per: str = "body", roots: str = "attach", nodes: int | None = None, structure: str = "tree"
) -> list[_Group]:
    """The tactics (groups of actuator indices with parents), in depth-first order."""
    if per not in PER or roots not in ROOTS or structure not in STRUCTURES:
        raise SuggestError(f"per must be one of {PER}, roots one of {ROOTS}, structure one of {STRUCTURES}")
    if robot.num_actuators == 0:
        raise SuggestError(f"{robot.source}: the robot has no actuators")
    tree = _Tree(robot)
    groups = _initial_groups(robot, tree, per)
    _handle_roots(groups, tree, roots)
    if per == "limb":
        _merge_limbs(groups)
    if nodes is not None:
        _reduce_to(groups, nodes, tree)
    ordered = _restructure(groups, structure)
    names: set[str] = set()
    for g in ordered:  # unique names
        base, k = g.name, 2
        while g.name in names:
            g.name, k = f"{base}_{k}", k + 1
        names.add(g.name)
    return ordered


def _selector(robot: RobotModel, index: int) -> str:
    from bsn.graph.resolve import select_actuators

    a = robot.actuators[index]
    for name in a.names:
        if select_actuators(name, robot) == ([index], None) and not set(name) & set(".*+?[](){}|^$\\"):
            return name
    return str(index)


def render_spec(
    robot: RobotModel,
    groups: list[_Group],
    name: str,
    robot_yaml: str,
    options: str,
    schema: str | None = None,
    notes: list[str] | None = None,
    train_yaml: str | None = None,
) -> str:
    """YAML text of a spec, with comments naming actuators, bodies and each edge's reason; `notes` are
    further header comments (what a task chose), `train_yaml` a train mapping to write."""
    lines = [f"# yaml-language-server: $schema={schema}"] if schema else []
    lines += [
        f"# Suggested by `bsn suggest` ({options}) from {robot.source}:",
        f"# {robot.num_actuators} actuators in {len(groups)} tactics. Edit freely; `bsn validate` checks the result.",
        *(f"# {note}" for note in notes or []),
        f"name: {name}",
        f"robot: {robot_yaml}",
        *([f"train: {train_yaml}"] if train_yaml else []),
        "tactics:",
    ]
    for g in groups:
        acts = [robot.actuators[i] for i in g.actuators]
        moved = ", ".join(f"{a.label} (body {a.body})" if a.body else a.label for a in acts)
        lines.append(f"  # {g.name}: {moved}")
        if g.parent is not None:
            lines.append(f"  # parent {g.parent.name}: {g.reason}")
        selectors = ", ".join(_selector(robot, i) for i in g.actuators)
        parents = f", parents: [{g.parent.name}]" if g.parent is not None else ""
        lines.append(f"  - {{name: {g.name}, actuators: [{selectors}]{parents}}}")
    return "\n".join(lines) + "\n"


def suggest(
    *,
    env: str | None = None,
    mjcf: str | Path | None = None,
    urdf: str | Path | None = None,
    per: str = "body",
    roots: str = "attach",
    nodes: int | None = None,
    structure: str = "tree",
    name: str | None = None,
    relative_to: Path | None = None,
    wrap_env: str | None = None,
    task: str | None = None,
) -> str:
    """Spec text for a robot given as a Gymnasium env id, an MJCF path or a URDF path.

    Paths are written relative to `relative_to` (the output file's folder) when given.
    `wrap_env` (e.g. "Ant-v5") writes `robot: {env: ..., kwargs: {xml_file: MJCF}}` so the
    spec can be trained: the env supplies the reward, the MJCF the robot. `task` ("walk" or
    "reach") writes `robot: {urdf: ..., task: walk}` instead: bsn builds the environment, and
    the robot is read from the model that environment runs (so a model the task cannot use
    is refused here)."""
    from bsn.robots import load_robot

    if task is not None:
        if env is not None or wrap_env is not None:
            raise SuggestError("--task builds the environment for an MJCF or URDF robot; an env brings its own")
        if task not in TASK_NAMES:
            raise SuggestError(f"unknown task {task!r}; use one of {', '.join(TASK_NAMES)}")
        from bsn.tasks.model import actuation_notes, build, robot_of
        from bsn.tasks.suggested import suggested_walk

        kind = "mjcf" if mjcf else "urdf"
        if task == "walk":
            choice = suggested_walk(mjcf or urdf, kind)
            built, task_fields, train_fields = choice.built, choice.task, choice.train
            notes = actuation_notes(built, task_fields) + choice.notes
        else:
            built, task_fields, train_fields, notes = build(mjcf or urdf, task_params(task), kind), {}, {}, []
        robot = robot_of(built)
    else:
        notes, task_fields, train_fields = [], {}, {}
        robot = load_robot(env=env, mjcf=mjcf, urdf=urdf)
    groups = suggest_groups(robot, per=per, roots=roots, nodes=nodes, structure=structure)
    if env is not None:
        robot_yaml, default_name = f"{{env: {env}}}", env
    else:
        path = Path(mjcf or urdf).resolve()
        if relative_to is not None:
            path = Path(os.path.relpath(path, relative_to))
        robot_yaml, default_name = f"{{{'mjcf' if mjcf else 'urdf'}: {path}}}", Path(mjcf or urdf).stem
        if task is not None:
            task_yaml = _flow_mapping({"name": task, **task_fields}) if task_fields else task
            robot_yaml = f"{{{'mjcf' if mjcf else 'urdf'}: {path}, task: {task_yaml}}}"
        if wrap_env is not None:
            if mjcf is None:
                raise SuggestError("--env wraps an MJCF robot in a Gymnasium env; a URDF cannot be")
            robot_yaml = f"{{env: {wrap_env}, kwargs: {{xml_file: {path}}}}}"
    options = f"per={per}, roots={roots}, structure={structure}" + (f", nodes={nodes}" if nodes else "")
    options += f", task={task}" if task else ""
    spec_name = name or re.sub(r"[^a-z0-9]+", "_", f"{default_name}_{len(groups)}p".lower()).strip("_")
    schema = SCHEMA_FILE if SCHEMA_FILE.is_file() else None
    if schema is not None and relative_to is not None:
        schema = Path(os.path.relpath(schema, relative_to))
    train_yaml = _flow_mapping(train_fields) if train_fields else None
    return render_spec(
        robot, groups, spec_name, robot_yaml, options, str(schema) if schema else None, notes, train_yaml
    )


def _flow_mapping(fields: dict) -> str:
    """{key: value, ...} as one line of YAML flow text that loads back as `fields`."""
    return yaml.safe_dump(fields, default_flow_style=True, sort_keys=False, width=10**6).strip()
