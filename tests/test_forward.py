"""Forward distances of evaluation episodes: measured (bsn.training.evaluation), kept by runs, exported
beside the returns (bsn/study/forward.py)."""

import csv

import gymnasium as gym
import numpy as np
import pytest
from typer.testing import CliRunner

import bsn.tasks  # noqa: F401  (registers bsn/Walk-v0)
from bsn.storage.run_dir import RunDir, read_csv
from bsn.study import forward
from bsn.training.evaluation import evaluate, evaluate_episodes
from bsn.training.trainer import resume, train
from bsn_cli.main import app
from conftest import ROOT, TINY_HOPPER_TRAINING

QUADRUPED = ROOT / "examples" / "new_robot" / "quadruped.urdf"
TINY = TINY_HOPPER_TRAINING


class Shifted(gym.Wrapper):
    """Reports every x_position 5 m further on: an env whose episodes do not start at x = 0."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, {**info, "x_position": info["x_position"] + 5.0}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {**info, "x_position": info["x_position"] + 5.0}


def test_each_episodes_distance_is_where_it_ended_minus_where_it_was_reset():
    env = Shifted(gym.make("bsn/Walk-v0", model=str(QUADRUPED), max_episode_steps=40))
    push = np.linspace(-1, 1, env.action_space.shape[0]).astype(np.float32)

    def policy(obs):
        return np.clip(push * np.sign(obs[0] - 0.3), -1, 1)

    episodes = evaluate_episodes(policy, env, 3, seed=7)
    expected = []
    for k in range(3):  # the same episodes by hand
        _, info = env.reset(seed=7 + k)
        start, done = info["x_position"], False
        obs = env.unwrapped._get_obs()
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            done = terminated or truncated
        expected.append(info["x_position"] - start)
    assert episodes.forward == pytest.approx(expected) and any(abs(d) > 1e-3 for d in expected)
    assert all(abs(d) < 4 for d in episodes.forward)  # distances, not places
    assert evaluate(policy, env, 3, seed=7) == episodes.returns


def test_an_env_that_reports_no_position_measures_no_distance():
    env = gym.make("Pendulum-v1", max_episode_steps=5)
    episodes = evaluate_episodes(lambda obs: np.zeros(1, dtype=np.float32), env, 2, seed=0)
    assert episodes.forward is None and len(episodes.returns) == 2


def test_a_run_keeps_each_evaluations_distances_and_exports_them_beside_the_returns(write_spec, tmp_path):
    run = train(
        write_spec(TINY, "tiny.yaml"), steps=200, run_dir=tmp_path / "r", threads=1, progress=False, log=lambda *_: None
    )
    rows = read_csv(run.run_dir / "evaluations.csv")
    assert [len(r["forward"].split()) for r in rows] == [2, 2]  # Hopper-v5 reports x_position
    kept = RunDir(run.run_dir).evaluations()
    assert kept[0]["forward"] == pytest.approx([float(x) for x in rows[0]["forward"].split()])
    result = CliRunner().invoke(
        app, ["results", "export", str(run.run_dir), "--env", "hop", "--out", str(tmp_path / "results")]
    )
    assert result.exit_code == 0, result.output
    assert "hop_forward.csv: 2 rows of forward distance per evaluation episode" in result.output.replace("\n", "")
    exported = forward.read(tmp_path / "results" / "hop_forward.csv")
    assert [(r.algo, r.seed, r.step) for r in exported] == [("tiny_hopper", 0, 100), ("tiny_hopper", 0, 200)]
    assert exported[1].forward == pytest.approx(kept[1]["forward"], abs=5e-4)
    with open(tmp_path / "results" / "hop_forward.csv") as f:
        first = next(csv.DictReader(f))
    assert float(first["mean_forward"]) == pytest.approx(np.mean(kept[0]["forward"]), abs=5e-4)
    # exported again with another run: each (algo, seed) replaces its own rows, the others stay
    other = forward.ForwardRow("other", 1, 100, (1.0, 3.0), "abc")
    forward.export([other], tmp_path / "results", "hop")
    again = forward.read(tmp_path / "results" / "hop_forward.csv")
    assert len(again) == 3 and again[0].algo == "other" and again[0].mean == 2.0


def test_a_run_begun_before_distances_were_measured_resumes_with_its_columns(write_spec, tmp_path):
    run = train(
        write_spec(TINY, "tiny.yaml"), steps=150, run_dir=tmp_path / "r", threads=1, progress=False, log=lambda *_: None
    )
    path = run.run_dir / "evaluations.csv"
    old = [{k: v for k, v in r.items() if k != "forward"} for r in read_csv(path)]
    with open(path, "w", newline="") as f:  # as an older bsn wrote it
        writer = csv.DictWriter(f, list(old[0]))
        writer.writeheader()
        writer.writerows(old)
    resumed = resume(run.run_dir, steps=300, progress=False, log=lambda *_: None)
    assert resumed.step == 300
    rows = read_csv(path)
    assert [int(r["step"]) for r in rows] == [100, 150, 200, 300] and "forward" not in rows[0]
    assert forward.from_run_dirs([run.run_dir]) == []


def test_plot_from_a_folder_draws_and_tabulates_the_distances_beside_the_returns(tmp_path):
    from bsn.study import evaluations

    folder = tmp_path / "results"
    walked = {("bsn", 0): (10.0, 20.0), ("bsn", 1): (12.0, 22.0), ("one", 0): (1.0, 2.0), ("one", 1): (3.0, 4.0)}
    evaluations.write(
        evaluations.csv_path(folder, "walk"),
        [
            evaluations.Evaluation(algo, seed, step, 100.0 * m, 0.0, (100.0 * m,), "abc")
            for (algo, seed), metres in walked.items()
            for step, m in zip((500, 1000), metres, strict=True)
        ],
    )
    forward.export(
        [
            forward.ForwardRow(algo, seed, step, (m - 0.5, m + 0.5), "abc")
            for (algo, seed), metres in walked.items()
            for step, m in zip((500, 1000), metres, strict=True)
        ],
        folder,
        "walk",
    )
    result = CliRunner().invoke(app, ["plot", "--from", str(folder), "--reference", "one"])
    assert result.exit_code == 0, result.output
    for name in ("walk_forward.png", "walk_forward.svg", "walk_forward_seeds.png", "walk_forward.md"):
        assert (folder / name).is_file(), name
    table = (folder / "walk_forward.md").read_text()
    # metres with one decimal: at 1,000 steps bsn's seeds walked 20 and 22 m, one's 2 and 4
    assert "| bsn | 2 | 21.0 [20.0, 22.0] (21.0) |" in table
    assert "| bsn | 2 | +18.0 [+16.0, +20.0] | 1.00 [1.00, 1.00] |" in table
    assert "| bsn | 2 | 2100 [2000, 2200] (2100) |" in (folder / "walk.md").read_text()  # returns as before
    assert table.startswith("| walk_forward (m) | seeds |")
    # A label with returns but no distances is named once; a broken distance file does not stop the folder.
    evaluations.write(
        evaluations.csv_path(folder, "walk"),
        [
            *evaluations.read(evaluations.csv_path(folder, "walk")),
            evaluations.Evaluation("sb3", 0, 1000, 5.0, 0.0, (5.0,), "abc"),
        ],
    )
    named = CliRunner().invoke(app, ["plot", "--from", str(folder), "--reference", "sb3"])
    assert named.exit_code == 0 and "'sb3' has returns but no forward distances" in named.stderr.replace("\n", "")
    forward.csv_path(folder, "walk").write_text(",".join(forward.FIELDS) + "\n")
    broken = CliRunner().invoke(app, ["plot", "--from", str(folder)])
    assert broken.exit_code == 0 and "no forward distances in it" in broken.stderr.replace("\n", "")
    assert (folder / "walk.png").is_file()


def test_an_export_writes_every_file_before_it_prints(write_spec, tmp_path, monkeypatch):
    """`bsn results export ... | head -1` closes the pipe after one line: no file may depend on the printing."""
    import bsn_cli.main as cli

    run = train(
        write_spec(TINY, "tiny.yaml"), steps=200, run_dir=tmp_path / "r", threads=1, progress=False, log=lambda *_: None
    )

    def closed_pipe(*args, **kwargs):
        raise BrokenPipeError

    monkeypatch.setattr(cli.out, "print", closed_pipe)
    CliRunner().invoke(app, ["results", "export", str(run.run_dir), "--env", "hop", "--out", str(tmp_path / "o")])
    assert {p.name for p in (tmp_path / "o").iterdir()} >= {"hop_evaluations.csv", "hop_forward.csv"}
