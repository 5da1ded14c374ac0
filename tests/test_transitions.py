"""What the trainer stores for termination against truncation, on a scripted environment.

Termination: the state is terminal, done = 1 (no bootstrap). Truncation by a time limit: the
state is not terminal, so done = 0 when bootstrap_on_truncation (the default) and 1 otherwise
(the paper preset). Either way next_obs is the episode's last observation, never the reset one,
and the next transition starts from the reset observation.
"""

import gymnasium as gym
import numpy as np
import pytest
import torch

from bsn.graph.resolve import resolve
from bsn.spec.models import load_spec
from bsn.storage import checkpoint
from bsn.storage.run_dir import read_csv
from bsn.training import envs
from bsn.training.agent import BSACAgent
from bsn.training.trainer import apply_overrides, train

torch.set_num_threads(1)

SPEC = """
name: scripted
robot: {env: InvertedPendulum-v5}
policy: {hidden: [8, 8]}
tactics:
  - {name: cart, actuators: [0]}
train:
  critic_hidden: [8, 8]
  batch_size: 16
  learning_starts: 18
  eval_every: 1000
  eval_episodes: 1
  checkpoint_every: 1000
"""

# (how the episode ends, its length): episode 0 terminates, 1 is cut by the time limit, 2 runs on
SCRIPT = [("terminated", 3), ("truncated", 4), ("running", 100)]
STEPS = 20  # updates at steps 18, 19 and 20


class ScriptedEnv(gym.Env):
    """Observation [episode, t, 0]; reward 10 * episode + t; actions recorded."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float64)
    action_space = gym.spaces.Box(-3.0, 3.0, (1,), np.float32)  # InvertedPendulum's bounds

    def __init__(self):
        self.episode, self.t, self.actions = -1, 0, []

    def _obs(self):
        return np.array([self.episode, self.t, 0.0])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.episode, self.t = self.episode + 1, 0
        return self._obs(), {}

    def step(self, action):
        self.actions.append(np.array(action, dtype=np.float64))
        self.t += 1
        kind, length = SCRIPT[min(self.episode, len(SCRIPT) - 1)]
        ended = self.t == length
        return (
            self._obs(),
            float(10 * self.episode + self.t),
            ended and kind == "terminated",
            ended and kind == "truncated",
            {},
        )


@pytest.mark.parametrize(
    "overrides, bootstrap",
    [
        ({"learning_starts": 16}, True),  # = batch_size: updates from step 16
        ({"bootstrap_on_truncation": False}, False),  # learning_starts 18 > batch_size 16: from step 18
        ({"preset": "paper", "learning_starts": 18}, False),
    ],
    ids=["default", "no-bootstrap", "paper"],
)
def test_termination_and_truncation_are_stored_apart(write_spec, tmp_path, monkeypatch, overrides, bootstrap):
    made = []

    def make(spec):
        made.append(ScriptedEnv())
        return made[-1]

    monkeypatch.setattr(envs, "make_training_env", make)
    result = train(
        write_spec(SPEC),
        steps=STEPS,
        run_dir=tmp_path / "run",
        threads=1,
        progress=False,
        log=lambda *_: None,
        overrides=overrides,
    )
    state = checkpoint.load(checkpoint.checkpoints(result.run_dir / "checkpoints")[-1])
    buf = state["buffer"]
    rows = []
    for episode, (kind, length) in enumerate(SCRIPT):
        for t in range(1, length + 1):
            ended = t == length
            done = kind == "terminated" and ended or (kind == "truncated" and ended and not bootstrap)
            rows.append(([episode, t - 1, 0], [episode, t, 0], 10 * episode + t, float(done)))
    rows = rows[:STEPS]
    obs, next_obs, reward, done = (torch.tensor([r[k] for r in rows], dtype=torch.float32) for k in range(4))
    assert buf["obs"].shape[0] == STEPS
    assert torch.equal(buf["obs"], obs)
    assert torch.equal(buf["next_obs"], next_obs)  # the final observation at both kinds of end
    assert torch.equal(buf["reward"], reward)
    assert torch.equal(buf["done"], done)
    # an update at every step from max(learning_starts, batch_size) on (the buffer fills one row a step)
    starts = overrides.get("learning_starts", 18)
    assert state["episodes"] == 2 and state["updates"] == STEPS - starts + 1
    # The buffer holds normalised actions in [-1, 1]; the env was given centre + half_range * u (+-3 here).
    env_actions = torch.tensor(np.array(made[0].actions), dtype=torch.float32)
    torch.testing.assert_close(env_actions, 3.0 * buf["action"])
    assert buf["action"].abs().max() <= 1.0 and env_actions.abs().max() > buf["action"].abs().max()
    # Warm-up (random_steps, 5,000 by default; 0 in the paper preset): uniform actions in [-1, 1] from
    # the run's seeded generator, one draw per step; afterwards the policy's.
    uniform = torch.tensor(np.random.default_rng(0).uniform(-1.0, 1.0, (STEPS, 1)), dtype=torch.float32)
    if "preset" in overrides:
        assert not set(buf["action"].flatten().tolist()) & set(uniform.flatten().tolist())
        # The policy's stochastic action on the current observation: the agent as the trainer builds it
        # (torch seeded with the run's seed), sampled once per step, until the first update (step 18).
        spec = apply_overrides(load_spec(tmp_path / "spec.yaml"), {**overrides, "total_steps": STEPS})
        torch.manual_seed(0)
        agent = BSACAgent(resolve(spec), 3, spec.policy, spec.train)
        want = torch.cat([agent.actor.act(o.view(1, 3), deterministic=False) for o in obs[:starts]])
        torch.testing.assert_close(buf["action"][:starts], want)
    else:
        assert torch.equal(buf["action"], uniform)
    # The episode in progress (episode 2, 13 steps in) and the finished ones' mean return in the log.
    assert state["episode"] == [sum(20.0 + t for t in range(1, 14)), 13]
    (row,) = [r for r in read_csv(result.run_dir / "metrics.csv") if int(r["step"]) == STEPS]
    assert float(row["charts/episode_return"]) == (1 + 2 + 3 + 11 + 12 + 13 + 14) / 2 and int(row["episodes"]) == 2
