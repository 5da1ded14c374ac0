"""Feed the CLI bad input, as a new user would, and check what comes back.

    .venv/bin/python scripts/probe_bad_inputs.py [--area AREA] [--verbose]

Each case runs one `bsn` command in a scratch folder. A case passes when the command exits non-zero
with a clear message (no traceback, the last line an `error:` or a usage error naming the option, a
FILE:LINE where the case says so), and the scratch folder is unchanged afterwards: no file written,
changed or removed (a run or results file given to it included). Prints a table by area; exits 1
if any case fails. Each case starts a Python process (about 2 s), so all of them take minutes.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BSN = [sys.executable, "-m", "bsn_cli.main"]

HOPPER = """name: probe
robot: {{env: Hopper-v5}}
train: {{random_steps: 100, learning_starts: 100, batch_size: 32, critic_hidden: [32, 32]{train}}}
tactics:
  - {{name: thigh, actuators: [thigh_joint]}}
  - {{name: leg, actuators: [leg_joint], parents: [thigh]}}
  - {{name: foot, actuators: [foot_joint], parents: [leg]}}
"""


def hopper(train: str = "", **replace: str) -> str:
    text = HOPPER.format(train=train)
    for old, new in replace.items():
        text = text.replace(old.replace("_", " "), new)
    return text


def walk_spec(task: str) -> str:
    return f"""name: probe_walk
robot: {{urdf: quadruped.urdf, task: {{name: walk, {task}}}}}
tactics:
  - {{name: body, actuators: [".*"]}}
"""


def chain_urdf(links: list[str], joints: list[tuple[str, str, str]]) -> str:
    body = "".join(f'<link name="{n}"/>' for n in links)
    body += "".join(
        f'<joint name="{j}" type="revolute"><parent link="{p}"/><child link="{c}"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for j, p, c in joints
    )
    return f'<robot name="r">{body}</robot>'


@dataclass
class Case:
    area: str
    name: str
    argv: list[str]
    files: dict[str, str] = field(default_factory=dict)
    location: str | None = None  # a regex the message must hold, e.g. "spec.yaml:3"
    needs_run: bool = False  # the scratch folder gets a finished 300-step run in run/


EVALS = "algo,seed,step,mean_return,std_return,returns,commit\n"
CASES = [
    # Spec values: refused by `bsn validate` with FILE:LINE.
    *(
        Case("spec values", name, ["validate", "spec.yaml"], {"spec.yaml": text}, r"spec\.yaml:\d+")
        for name, text in [
            ("alpha -1", hopper(", alpha: -1")),
            ("alpha nan", hopper(", alpha: .nan")),
            ("lr inf", hopper(", actor_lr: .inf")),
            ("buffer below batch", hopper(", buffer_size: 8")),
            ("log_std order", hopper(", log_std_min: 3")),
            ("learning_starts below batch", hopper(", learning_starts: 8").replace("learning_starts: 100, ", "")),
            ("batch_size a string", hopper(", gamma: '0.99'")),
            ("gamma above 1", hopper(", gamma: 1.5")),
            ("unknown train field", hopper(", lernig_rate: 1e-3")),
            ("algorithm unknown", hopper(", algorithm: ppo")),
            ("crossq with the paper preset", hopper(", algorithm: crossq, preset: paper")),
            ("name ..", hopper().replace("name: probe", 'name: ".."')),
            ("name with a slash", hopper().replace("name: probe", "name: a/b")),
            ("name 300 characters", hopper().replace("name: probe", "name: " + "x" * 300)),
            ("a parent that is no tactic", hopper().replace("parents: [thigh]", "parents: [knee]")),
            (
                "a cycle of tactics",
                hopper().replace("actuators: [thigh_joint]}", "actuators: [thigh_joint], parents: [foot]}"),
            ),
            ("an actuator twice", hopper().replace("[leg_joint]", "[thigh_joint]")),
            ("an actuator the robot lacks", hopper().replace("[foot_joint]", "[toe_joint]")),
            ("an actuator left out", hopper().replace("[foot_joint]", "[]")),
            ("no tactics", "name: probe\nrobot: {env: Hopper-v5}\ntactics: []\n"),
            ("an env gymnasium lacks", hopper().replace("Hopper-v5", "Hoper-v5")),
            ("500 nested lists", "name: " + "[" * 500 + "\n"),
            ("not YAML", "name: probe\n  robot: : :\n"),
            ("a YAML list, not a mapping", "- 1\n- 2\n"),
        ]
    ),
    *(
        Case("task values", name, ["validate", "spec.yaml"], {"spec.yaml": walk_spec(task)}, r"spec\.yaml:\d+")
        for name, task in [
            ("control_dt 1e9", "control_dt: 1e9"),
            ("forward_weight nan", "forward_weight: .nan"),
            ("forward_weight a string", "forward_weight: '2'"),
            ("healthy_z negative", "healthy_z: [-1, -0.5]"),
            ("healthy_z a boolean", "healthy_z: [true, 2]"),
            ("action_scale 0", "action_scale: 0"),
            ("timestep 1e-12", "timestep: 1e-12"),
            ("stiffness -5", "stiffness: -5"),
            ("actuation unknown", "actuation: velocity"),
            ("a task field that does not exist", "speed: 2"),
        ]
    ),
    # Robot description files.
    Case("robot files", "an empty URDF", ["suggest", "empty.urdf"], {"empty.urdf": ""}),
    Case("robot files", "a URDF that is not XML", ["suggest", "bad.urdf"], {"bad.urdf": "<robot><link"}),
    Case(
        "robot files",
        "links in a cycle",
        ["suggest", "cycle.urdf"],
        {"cycle.urdf": chain_urdf(["a", "b", "c"], [("j1", "a", "b"), ("j2", "b", "c"), ("j3", "c", "a")])},
    ),
    Case("robot files", "a self-loop", ["suggest", "loop.urdf"], {"loop.urdf": chain_urdf(["a"], [("j1", "a", "a")])}),
    Case(
        "robot files",
        "two links of one name",
        ["suggest", "twins.urdf"],
        {"twins.urdf": chain_urdf(["a", "b", "b"], [("j1", "a", "b")])},
    ),
    Case(
        "robot files",
        "two joints of one name",
        ["suggest", "joints.urdf", "--task", "reach"],
        {"joints.urdf": chain_urdf(["a", "b", "c"], [("j", "a", "b"), ("j", "b", "c")])},
    ),
    Case("robot files", "a file that does not exist", ["suggest", "missing.urdf"]),
    Case(
        "robot files",
        "a 2,000-link chain with a cycle at its end",
        ["suggest", "chain.urdf"],
        {
            "chain.urdf": chain_urdf(
                [f"l{i}" for i in range(2000)],
                [(f"j{i}", f"l{i}", f"l{i + 1}") for i in range(1999)] + [("back", "l1999", "l0")],
            )
        },
    ),
    Case(
        "robot files",
        "an MJCF that does not compile",
        ["suggest", "bad.xml"],
        {"bad.xml": "<mujoco><worldbody><body/>"},
    ),
    Case(
        "robot files",
        "a one-legged robot that cannot stand (walk)",
        ["validate", "spec.yaml"],
        {
            "spec.yaml": "name: pogo\nrobot: {mjcf: pogo.xml, task: walk}\ntactics:\n  - {name: leg, actuators: ['.*']}\n",
            "pogo.xml": '<mujoco><worldbody><body name="torso" pos="0 0 1"><freejoint/><geom type="sphere" size="0.1"/>'
            '<body name="leg"><joint name="hip" type="hinge" axis="0 1 0" range="-1 1"/>'
            '<geom type="capsule" fromto="0 0 0 0.05 0 -0.4" size="0.04"/></body></body></worldbody></mujoco>',
        },
    ),
    # Command-line options.
    Case("options", "train --seed -1", ["train", "spec.yaml", "--seed", "-1"], {"spec.yaml": hopper()}),
    Case("options", "train --steps 0", ["train", "spec.yaml", "--steps", "0"], {"spec.yaml": hopper()}),
    Case(
        "options",
        "train --set of an unknown field",
        ["train", "spec.yaml", "--set", "train.nope=1"],
        {"spec.yaml": hopper()},
    ),
    Case(
        "options",
        "train --set of a bad value",
        ["train", "spec.yaml", "--set", "train.alpha=-1"],
        {"spec.yaml": hopper()},
    ),
    Case(
        "options", "train --run-dir a file", ["train", "spec.yaml", "--run-dir", "spec.yaml"], {"spec.yaml": hopper()}
    ),
    Case(
        "options",
        "train --run-dir a folder that is not a run",
        ["train", "spec.yaml", "--run-dir", "notes"],
        {"spec.yaml": hopper(), "notes/todo.txt": "mine"},
    ),
    Case(
        "options",
        "compare --seeds 0",
        ["compare", "--env", "Hopper-v5", "--algos", "sac:spec.yaml", "--seeds", "0"],
        {"spec.yaml": hopper()},
    ),
    Case(
        "options",
        "compare --workers 0",
        ["compare", "--env", "Hopper-v5", "--algos", "sac:spec.yaml", "--workers", "0"],
        {"spec.yaml": hopper()},
    ),
    Case("options", "compare --algos ''", ["compare", "--env", "Hopper-v5", "--algos", ""]),
    Case("options", "compare --algos of an unknown baseline", ["compare", "--env", "Hopper-v5", "--algos", "sb3-ppo2"]),
    Case("options", "codegen --obs-dim 0", ["codegen", "spec.yaml", "--obs-dim", "0"], {"spec.yaml": hopper()}),
    Case("options", "codegen --obs-dim -3", ["codegen", "spec.yaml", "--obs-dim", "-3"], {"spec.yaml": hopper()}),
    Case(
        "options",
        "compare of a URDF spec",
        ["compare", "--env", "Hopper-v5", "--algos", "q:spec.yaml"],
        {"spec.yaml": walk_spec("forward_weight: 1")},
    ),
    Case("options", "schema -o into a missing folder", ["schema", "-o", "nowhere/schema.json"]),
    Case("options", "eval of a folder that is no run", ["eval", "notes"], {"notes/todo.txt": "mine"}),
    # A finished run given bad instructions: refused, the run unchanged.
    Case("runs", "eval --episodes 0", ["eval", "run", "--episodes", "0"], needs_run=True),
    Case("runs", "eval --seed -1", ["eval", "run", "--seed", "-1"], needs_run=True),
    Case("runs", "resume with fewer steps than done", ["train", "--resume", "run", "--steps", "200"], needs_run=True),
    Case("runs", "resume --steps 0", ["train", "--resume", "run", "--steps", "0"], needs_run=True),
    Case(
        "runs",
        "export to an unknown format",
        ["export", "run", "--format", "tflite", "-o", "policy.tflite"],
        needs_run=True,
    ),
    Case("runs", "train into the finished run", ["train", "run/spec.yaml", "--run-dir", "run"], needs_run=True),
    # Results files: refused naming file and line, nothing written.
    *(
        Case(
            "results files",
            name,
            ["plot", "--from", "res", "--env", "Hopper-v5", "--out-dir", "res"],
            {"res/Hopper-v5_evaluations.csv": EVALS + rows},
            r"Hopper-v5_evaluations\.csv: line \d+" if rows else None,
        )
        for name, rows in [
            ("conflicting duplicate rows", "a,0,1000,5,0,5,abc\na,0,1000,6,0,6,abc\n"),
            ("a NaN mean_return", "a,0,1000,nan,0,nan,abc\n"),
            ("a header-only CSV", ""),
        ]
    ),
    Case(
        "results files",
        "export into a CSV with conflicting rows",
        ["results", "export", "run", "--env", "Hopper-v5", "--out", "res"],
        {"res/Hopper-v5_evaluations.csv": EVALS + "probe,0,100,5,0,5,abc\nprobe,0,100,6,0,6,abc\n"},
        r"Hopper-v5_evaluations\.csv: line \d+",
        needs_run=True,
    ),
]


def snapshot(folder: Path) -> dict[str, str]:
    """Every file under `folder` by relative path, with a hash of its bytes (MuJoCo's log left out)."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != "MUJOCO_LOG.TXT"
    }


def make_run(cache: Path) -> Path:
    """A finished 300-step run of the probe spec, made once and copied into each case that needs it."""
    run = cache / "run"
    if not (run / "config.json").exists():
        cache.mkdir(parents=True, exist_ok=True)
        (cache / "spec.yaml").write_text(hopper(", checkpoint_every: 300, eval_every: 300, eval_episodes: 1"))
        cmd = [*BSN, "train", "spec.yaml", "--steps", "300", "--run-dir", "run", "--threads", "1"]
        subprocess.run(cmd, cwd=cache, check=True, capture_output=True, env=_env())
    return run


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), *sys.path]), COLUMNS="200")


def run_case(case: Case, scratch: Path, run: Path | None) -> tuple[bool, str]:
    """(passed, why not or the message)."""
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir(parents=True)
    for name, text in case.files.items():
        (scratch / name).parent.mkdir(parents=True, exist_ok=True)
        (scratch / name).write_text(text)
    shutil.copy(ROOT / "examples" / "new_robot" / "quadruped.urdf", scratch / "quadruped.urdf")
    if run is not None:
        shutil.copytree(run, scratch / "run")
    before = snapshot(scratch)
    try:
        done = subprocess.run([*BSN, *case.argv], cwd=scratch, capture_output=True, text=True, timeout=300, env=_env())
    except subprocess.TimeoutExpired:
        return False, "hung (300 s)"
    output = (done.stdout + done.stderr).strip()
    lines = [line.strip(" │╭╰─") for line in output.splitlines() if line.strip(" │╭╰─")]
    boxed = [lines[i + 1] for i, line in enumerate(lines[:-1]) if line.startswith("Error")]  # Typer's usage box
    message = next((line for line in lines if re.match(r"error:|\S+:\d+:\d+: ", line)), None) or next(iter(boxed), None)
    message = message or (lines[-1] if lines else "")
    changed = sorted(k for k in set(before) | set(snapshot(scratch)) if before.get(k) != snapshot(scratch).get(k))
    if done.returncode == 0:
        return False, f"exit 0: {message}"
    if "Traceback" in output:
        return False, "traceback: " + (lines[-1] if lines else "")
    # `bsn validate` reports each problem as FILE:LINE:COL: what; the others an `error:` line or Typer's usage box.
    if not re.search(r"^(error:|\S+:\d+:\d+: |Usage: )", output, re.M):
        return False, f"no error message: {message}"
    if case.location and not re.search(case.location, output):
        return False, f"no {case.location} in: {message}"
    if changed:
        return False, f"changed {', '.join(changed[:4])}: {message}"
    return True, message


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--area", help="only the cases of this area")
    parser.add_argument("--verbose", action="store_true", help="print every case's message")
    args = parser.parse_args()
    cases = [c for c in CASES if args.area in (None, c.area)]
    tally: dict[str, list[int]] = {}
    with tempfile.TemporaryDirectory(prefix="bsn-probe-") as tmp:
        tmp = Path(tmp)
        run = make_run(tmp / "cache") if any(c.needs_run for c in cases) else None
        for case in cases:
            passed, why = run_case(case, tmp / "scratch", run if case.needs_run else None)
            tally.setdefault(case.area, [0, 0])[0] += 1
            tally[case.area][1] += passed
            if not passed or args.verbose:
                print(f"{'ok  ' if passed else 'FAIL'} {case.area}: {case.name}: {why}", flush=True)
    print(f"\n{'area':<16} {'tried':>5} {'clear':>5}")
    for area, (tried, clear) in tally.items():
        print(f"{area:<16} {tried:>5} {clear:>5}")
    total, clear = sum(t for t, _ in tally.values()), sum(c for _, c in tally.values())
    print(f"{'all':<16} {total:>5} {clear:>5}")
    sys.exit(0 if clear == total else 1)


if __name__ == "__main__":
    main()
