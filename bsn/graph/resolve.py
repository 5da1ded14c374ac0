"""Resolve a spec against its robot: actuator selectors -> indices, parents -> a DAG.

`check` collects every problem it can find (structure first, then actuators, which
need the robot model) so a user fixes them all in one pass; `resolve` raises them.
"""

from __future__ import annotations

import difflib
import re

import networkx as nx

from bsn.errors import Problem, RobotModelError, SpecError
from bsn.graph.strategy import StrategyGraph, TacticNode
from bsn.robots import RobotModel, load_robot
from bsn.spec.models import Spec

_RANGE = re.compile(r"^\s*(\d+)\s*\.\.\s*(\d+)\s*$")
_REGEX_CHARS = set(".*+?[](){}|^$\\")


def robot_for(spec: Spec) -> RobotModel:
    """Load the spec's robot model. Raises RobotModelError."""
    r = spec.robot
    if r.env is not None:
        return load_robot(env=r.env, kwargs=spec.env_kwargs())
    if r.task is not None:  # read from the model the task's env runs, so actions match actuators
        from bsn.tasks.model import task_robot

        kind = "urdf" if r.urdf is not None else "mjcf"
        return task_robot(spec.resolve_path(r.urdf or r.mjcf), r.task, kind)
    if r.mjcf is not None:
        return load_robot(mjcf=spec.resolve_path(r.mjcf))
    return load_robot(urdf=spec.resolve_path(r.urdf))


def resolve(spec: Spec, robot: RobotModel | None = None) -> StrategyGraph:
    """The StrategyGraph of a spec. Raises SpecError listing every problem."""
    graph, problems = check(spec, robot)
    if problems:
        raise SpecError(problems)
    return graph


def check(spec: Spec, robot: RobotModel | None = None) -> tuple[StrategyGraph | None, list[Problem]]:
    """Every problem of a spec against its robot, and the graph when there are none."""
    src = spec.source
    problems = _check_structure(spec)
    if robot is None:
        try:
            robot = robot_for(spec)
        except RobotModelError as exc:
            field = next(k for k in ("env", "mjcf", "urdf") if getattr(spec.robot, k) is not None)
            problems.append(src.problem(("robot", field), str(exc)))
            return None, sorted(problems, key=lambda p: (p.line, p.col))
    if robot.num_actuators == 0:
        field = next(k for k in ("env", "mjcf", "urdf") if getattr(spec.robot, k) is not None)
        problems.append(src.problem(("robot", field), f"{robot.source}: the robot has no actuators"))
        return None, problems
    selections, select_problems = _resolve_actuators(spec, robot)
    problems += select_problems
    if problems:
        return None, sorted(problems, key=lambda p: (p.line, p.col))
    policy = spec.policy
    nodes = []
    for tactic, indices in zip(spec.tactics, selections, strict=True):
        net = tactic.network
        nodes.append(
            TacticNode(
                name=tactic.name,
                action_indices=tuple(indices),
                actuator_names=tuple(robot.actuators[i].label for i in indices),
                parents=tuple(tactic.parents),
                hidden=tuple(net.hidden if net and net.hidden else policy.hidden),
                activation=(net.activation if net and net.activation else policy.activation),
            )
        )
    return StrategyGraph(spec.name, nodes, robot, conditioning=policy.conditioning), []


def _check_structure(spec: Spec) -> list[Problem]:
    """Names, parents and cycles: everything that does not need the robot."""
    src = spec.source
    problems: list[Problem] = []
    first_index: dict[str, int] = {}
    for i, tactic in enumerate(spec.tactics):
        if tactic.name in first_index:
            line, _ = src.locate(("tactics", first_index[tactic.name], "name"))
            problems.append(
                src.problem(
                    ("tactics", i, "name"), f"duplicate tactic name {tactic.name!r} (first defined on line {line})"
                )
            )
        else:
            first_index[tactic.name] = i
        if not tactic.actuators:
            problems.append(src.problem(("tactics", i, "actuators"), f"tactic {tactic.name!r} has no actuators"))
    names = list(first_index)
    dag = nx.DiGraph()
    dag.add_nodes_from(names)
    edge_at: dict[tuple[str, str], tuple] = {}
    for i, tactic in enumerate(spec.tactics):
        seen: set[str] = set()
        for j, parent in enumerate(tactic.parents):
            where = ("tactics", i, "parents", j)
            if parent == tactic.name:
                problems.append(src.problem(where, f"tactic {tactic.name!r} lists itself as a parent (self-loop)"))
            elif parent not in first_index:
                problems.append(src.problem(where, f"unknown parent {parent!r}" + _suggest(parent, names, "tactics")))
            elif parent in seen:
                problems.append(src.problem(where, f"parent {parent!r} is listed twice"))
            else:
                dag.add_edge(parent, tactic.name)
                edge_at.setdefault((parent, tactic.name), where)
            seen.add(parent)
    for component in nx.strongly_connected_components(dag):
        if len(component) < 2:
            continue
        cycle = nx.find_cycle(dag.subgraph(component))
        path = " -> ".join([u for u, _ in cycle] + [cycle[0][0]])
        problems.append(src.problem(edge_at[cycle[-1]], f"cycle in the strategy network: {path}"))
    return problems


def _suggest(word: str, choices: list[str], what: str) -> str:
    close = difflib.get_close_matches(word, choices, n=5, cutoff=0.6)
    if close:
        return f"; did you mean {', '.join(close)}?"
    if not choices:
        return ""
    shown = choices if len(choices) <= 40 else choices[:40] + ["..."]
    return f"; {what} are: {', '.join(shown)}"


def select_actuators(selector: int | str, robot: RobotModel) -> tuple[list[int], str | None]:
    """Indices one selector picks (model order), or an error message."""
    n = robot.num_actuators
    if isinstance(selector, int):
        if 0 <= selector < n:
            return [selector], None
        return [], f"actuator index {selector} is out of range: the robot has {n} actuators (0..{n - 1})"
    match = _RANGE.match(selector)
    if match:
        lo, hi = int(match.group(1)), int(match.group(2))
        if lo > hi:
            return [], f"empty range {selector!r}: write low..high (inclusive)"
        if hi >= n:
            return [], f"range {selector!r} is out of range: the robot has {n} actuators (0..{n - 1})"
        return list(range(lo, hi + 1)), None
    exact = [a.index for a in robot.actuators if selector in a.names]
    if len(exact) == 1:
        return exact, None
    if len(exact) > 1:
        labels = ", ".join(f"{robot.actuators[i].label} (index {i})" for i in exact)
        return [], f"name {selector!r} fits several actuators: {labels}; select them by index or own name"
    names = robot.all_names()
    if not names:
        return [], (
            f"unknown actuator {selector!r}: this robot's actuators have no names "
            f"({robot.source}); select by index 0..{n - 1}"
        )
    if _REGEX_CHARS & set(selector):
        try:
            pattern = re.compile(selector)
        except re.error as exc:
            return [], f"invalid regular expression {selector!r}: {exc}"
        hits = [a.index for a in robot.actuators if any(pattern.fullmatch(name) for name in a.names)]
        if hits:
            return hits, None
        return [], f"pattern {selector!r} matches no actuator" + _suggest(selector, names, "actuator names")
    return [], f"unknown actuator {selector!r}" + _suggest(selector, names, "actuator names")


def _resolve_actuators(spec: Spec, robot: RobotModel) -> tuple[list[list[int]], list[Problem]]:
    src = spec.source
    problems: list[Problem] = []
    owner: dict[int, tuple[str, int]] = {}
    selections = []
    for i, tactic in enumerate(spec.tactics):
        written: list[int] = []
        for j, selector in enumerate(tactic.actuators):
            where = ("tactics", i, "actuators", j)
            indices, error = select_actuators(selector, robot)
            if error:
                problems.append(src.problem(where, error))
                continue
            for index in indices:
                label = f"{robot.actuators[index].label!r} (index {index})"
                if index in written:
                    problems.append(src.problem(where, f"actuator {label} is selected twice in tactic {tactic.name!r}"))
                    continue
                if index in owner and owner[index][0] != tactic.name:
                    other = owner[index][0]
                    problems.append(
                        src.problem(where, f"actuator {label} is claimed by two tactics: {other!r} and {tactic.name!r}")
                    )
                    continue
                owner.setdefault(index, (tactic.name, i))
                written.append(index)
        if written != sorted(written):
            ordered = ", ".join(robot.actuators[k].label for k in sorted(written))
            problems.append(
                src.problem(
                    ("tactics", i, "actuators"),
                    f"actuators of tactic {tactic.name!r} are not in the model's order, which is the order "
                    f"of the tactic's outputs; write them as [{ordered}]",
                )
            )
        selections.append(sorted(written))
    unclaimed = [a for a in robot.actuators if a.index not in owner]
    if unclaimed:
        listed = ", ".join(f"{a.label} (index {a.index})" for a in unclaimed)
        problems.append(src.problem(("tactics",), f"actuators not claimed by any tactic: {listed}", key=True))
    return selections, problems
