"""Training runs at toy scale: determinism, exact resume, damaged checkpoints, divergence, overrides."""

import json

import pytest
import torch

from bsn.storage import checkpoint
from bsn.storage.run_dir import RunDir, read_csv
from bsn.training.trainer import Trainer, TrainingError, resume, train
from conftest import TINY_HOPPER_TRAINING, broken_toolchain

TINY = TINY_HOPPER_TRAINING


def rows_without_time(path):
    return [{k: v for k, v in r.items() if not k.startswith("time/")} for r in read_csv(path)]


def run_tiny(write_spec, tmp_path, name, steps=300, seed=0, log=lambda *_: None, **kw):
    return train(
        write_spec(TINY, "tiny.yaml"),
        steps=steps,
        seed=seed,
        run_dir=tmp_path / name,
        threads=1,
        progress=False,
        log=log,
        **kw,
    )


def test_should_stop_interrupts_with_a_checkpoint_that_resumes(write_spec, tmp_path):
    asked = []

    def stop_at_130():  # asked before each step: True before step 131 is taken
        asked.append(1)
        return len(asked) > 130

    stopped = run_tiny(write_spec, tmp_path, "r", should_stop=stop_at_130)
    assert stopped.status == "interrupted" and stopped.step == 130
    assert [p.name for p in RunDir(stopped.run_dir).checkpoints()][-1] == "ckpt_0000000130.pt"
    resumed = resume(stopped.run_dir, progress=False, log=lambda *_: None, should_stop=lambda: False)
    assert resumed.status == "finished" and resumed.step == 300


def test_run_directory_contents(write_spec, tmp_path):
    result = run_tiny(write_spec, tmp_path, "a", overrides=["train.gamma=0.98"])
    d = result.run_dir
    for name in ("spec.yaml", "config.json", "versions.json", "metrics.csv", "evaluations.csv", "curve.png"):
        assert (d / name).is_file(), name
    assert list((d / "tb").iterdir()), "TensorBoard events missing"
    config = json.loads((d / "config.json").read_text())
    assert config["spec"]["train"]["gamma"] == 0.98 and config["seed"] == 0  # --set values are recorded
    assert config["overrides"] == {"gamma": 0.98}  # and which they were, so an export can tell
    assert RunDir(d).overridden() == {"gamma": (0.99, 0.98)}
    header = read_csv(d / "metrics.csv")[0].keys()
    for node in ("hip", "knee", "ankle"):
        assert {f"tactic/{node}/entropy", f"tactic/{node}/log_prob", f"tactic/{node}/alpha"} <= header
    evals = read_csv(d / "evaluations.csv")
    assert [int(r["step"]) for r in evals] == [100, 200, 300] and len(evals[0]["returns"].split()) == 2
    assert result.step == 300 and result.status == "finished"


def test_same_seed_gives_identical_metrics(write_spec, tmp_path):
    a = run_tiny(write_spec, tmp_path, "a")
    b = run_tiny(write_spec, tmp_path, "b")
    c = run_tiny(write_spec, tmp_path, "c", seed=1)
    assert rows_without_time(a.run_dir / "metrics.csv") == rows_without_time(b.run_dir / "metrics.csv")
    assert read_csv(a.run_dir / "evaluations.csv") == read_csv(b.run_dir / "evaluations.csv")
    assert rows_without_time(a.run_dir / "metrics.csv") != rows_without_time(c.run_dir / "metrics.csv")


@pytest.mark.parametrize(
    "compiled, algorithm, stop_at, noise_beta",
    [
        (False, "sac", 220, 0),
        (True, "sac", 220, 0),
        (False, "crossq", 220, 0),
        (False, "crossq", 249, 0),
        (False, "crossq", 220, 1),
    ],
    ids=["eager", "compiled", "crossq", "crossq-before-a-log-step", "pink-noise"],
)
def test_interrupted_and_resumed_equals_straight_through(
    write_spec, tmp_path, monkeypatch, compiled, algorithm, stop_at, noise_beta
):
    """CrossQ also carries across the stop its batch-renorm statistics with their pass count (a warm-up
    of 50 passes, so the renorm correction is on when it stops), the policy-delay counter (121 updates,
    steps 100-220, by a stop at 220: a counter restarted at 0 would shift the actor steps by one) and
    the last actor step's metrics (a stop at 249, after the 150th update, an actor step: step 250's row
    logs update 151, which has none, and reports the 150th's). Colored exploration noise carries its
    episode's sequence and its generator (a stop at 220 is mid-episode and mid-sequence)."""
    overrides = (["train.compile=true"] if compiled else []) + [f"train.algorithm={algorithm}"]
    overrides.append(f"train.exploration_noise_beta={noise_beta}")
    if algorithm == "crossq":
        overrides.append("train.batch_renorm={warmup_steps: 50}")
    messages = []
    straight = run_tiny(write_spec, tmp_path, "straight", overrides=overrides, log=messages.append)
    assert any("compiling the update" in m for m in messages) == compiled
    assert not any("torch.compile failed" in m for m in messages)
    original = Trainer._env_step

    def interrupt(self):
        if self.step == stop_at:  # mid-episode, between checkpoints: Ctrl-C
            raise KeyboardInterrupt
        original(self)

    monkeypatch.setattr(Trainer, "_env_step", interrupt)
    stopped = run_tiny(write_spec, tmp_path, "resumed", overrides=overrides)
    assert stopped.status == "interrupted" and stopped.step == stop_at
    monkeypatch.setattr(Trainer, "_env_step", original)
    resumed = resume(tmp_path / "resumed", progress=False, log=lambda *_: None)
    assert resumed.step == 300
    assert rows_without_time(straight.run_dir / "metrics.csv") == rows_without_time(resumed.run_dir / "metrics.csv")
    assert read_csv(straight.run_dir / "evaluations.csv") == read_csv(resumed.run_dir / "evaluations.csv")


def tensorboard_steps(run_dir) -> dict[str, list[int]]:
    """Every scalar tag's steps as TensorBoard shows them (a resumed run's purge applied), sorted:
    event files are read in name order, which two writers opened in the same second can invert."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run_dir / "tb"), purge_orphaned_data=True).Reload()
    return {tag: sorted(e.step for e in events.Scalars(tag)) for tag in events.Tags()["scalars"]}


@pytest.mark.parametrize(
    "stopped_in, at_step",
    [("the episodes", 200), ("the results store's write", 200), ("the CSV write", 200), ("the episodes", 300)],
)
def test_a_stop_during_an_evaluation_is_evaluated_again_on_resume(
    write_spec, tmp_path, monkeypatch, stopped_in, at_step
):
    """A Ctrl-C (or the sweep's signal) lands while step `at_step` is being evaluated: the checkpoint
    is taken at that step, and the resumed run evaluates it (once, with the returns an unstopped run
    gets) instead of going on without it; training and its logs are unchanged."""
    import bsn.training.trainer as trainer_module
    from bsn.storage.run_dir import CsvLog

    straight = run_tiny(write_spec, tmp_path, "straight")
    recorded = []  # what a results store (bsn compare's) received
    calls = []

    def stop_in_evaluation(real, after=False):  # each hook runs once per evaluation (steps 100, 200, 300)
        def wrapper(*args):
            calls.append(1)
            stop = len(calls) == at_step // 100
            if stop and not after:
                raise KeyboardInterrupt
            out = real(*args)
            if stop:
                raise KeyboardInterrupt
            return out

        return wrapper

    with monkeypatch.context() as patch:
        on_eval = recorded.append
        if stopped_in == "the episodes":
            patch.setattr(trainer_module, "evaluate_episodes", stop_in_evaluation(trainer_module.evaluate_episodes))
        elif stopped_in == "the results store's write":
            on_eval = stop_in_evaluation(recorded.append)
        else:  # the row is in the CSV, then the stop: the resumed run must not write it twice
            real_write = CsvLog.write
            patch.setattr(
                CsvLog,
                "write",
                lambda self, *a, **k: (
                    stop_in_evaluation(real_write, after=True)(self, *a, **k)
                    if self.path.name == "evaluations.csv"
                    else real_write(self, *a, **k)
                ),
            )
        interrupted = run_tiny(write_spec, tmp_path, "stopped", on_eval=on_eval)
    assert interrupted.status == "interrupted" and interrupted.step == at_step
    assert [e["step"] for e in interrupted.evaluations] == list(range(100, at_step, 100))
    resumed = resume(interrupted.run_dir, progress=False, log=lambda *_: None, on_eval=recorded.append)
    assert resumed.status == "finished" and [e["step"] for e in resumed.evaluations] == [100, 200, 300]
    assert read_csv(straight.run_dir / "evaluations.csv") == read_csv(resumed.run_dir / "evaluations.csv")
    assert rows_without_time(straight.run_dir / "metrics.csv") == rows_without_time(resumed.run_dir / "metrics.csv")
    assert tensorboard_steps(straight.run_dir) == tensorboard_steps(resumed.run_dir)
    # The results store heard of the stopped step again only where it had heard of it before the
    # stop, with the same record (so it keeps records by step).
    heard_twice = stopped_in == "the CSV write"
    assert sorted(e["step"] for e in recorded) == sorted([100, 200, 300] + [at_step] * heard_twice)
    straight_returns = {int(r["step"]): r["returns"] for r in read_csv(straight.run_dir / "evaluations.csv")}
    assert all(" ".join(f"{x:.3f}" for x in e["returns"]) == straight_returns[e["step"]] for e in recorded)


@pytest.mark.parametrize("stop_at, status", [(130, "interrupted"), (None, "finished")], ids=["stopped", "at the end"])
def test_a_second_stop_during_the_checkpoint_save_saves_it_again(write_spec, tmp_path, monkeypatch, stop_at, status):
    """A second Ctrl-C while the stop's checkpoint (or the final one) is being written: the save is
    redone, not lost; a run whose steps were all taken stays finished."""
    real_save = checkpoint.save_atomic
    cut_short = []

    def save_interrupted_once(state, path):
        if not cut_short and state["step"] == (stop_at or 300):
            cut_short.append(state["step"])
            raise KeyboardInterrupt
        return real_save(state, path)

    monkeypatch.setattr(checkpoint, "save_atomic", save_interrupted_once)
    asked = []

    def should_stop():  # asked before each step: with stop_at 130, True before step 131
        asked.append(1)
        return stop_at is not None and len(asked) > stop_at

    try:
        result = run_tiny(write_spec, tmp_path, "r", should_stop=should_stop)
    except KeyboardInterrupt:  # caught here: pytest would take it for a Ctrl-C and stop the suite
        pytest.fail("the second stop escaped the save instead of the save being redone")
    assert cut_short == [stop_at or 300] and result.status == status and result.step == (stop_at or 300)
    assert checkpoint.step_of(RunDir(result.run_dir).checkpoints()[-1]) == result.step


def test_a_failed_compilation_is_reported_and_training_goes_on_eagerly(write_spec, tmp_path, monkeypatch):
    from bsn.training import update

    monkeypatch.setattr(update, "compiled", broken_toolchain)
    messages = []
    fallback = run_tiny(write_spec, tmp_path, "fallback", overrides=["train.compile=true"], log=messages.append)
    eager = run_tiny(write_spec, tmp_path, "eager")
    failed = [m for m in messages if "torch.compile failed" in m]
    assert len(failed) == 1 and "No working C++ compiler" in failed[0] and "eager mode" in failed[0]
    assert fallback.status == "finished" and fallback.step == 300
    assert rows_without_time(fallback.run_dir / "metrics.csv") == rows_without_time(eager.run_dir / "metrics.csv")


def test_checkpoints_load_weights_only_and_corruption_is_reported(write_spec, tmp_path):
    run = run_tiny(write_spec, tmp_path, "a")
    found = checkpoint.checkpoints(run.run_dir / "checkpoints")
    assert [p.name for p in found] == ["ckpt_0000000150.pt", "ckpt_0000000300.pt"]
    state = torch.load(found[-1], weights_only=True)
    assert state["step"] == 300 and state["buffer"]["obs"].shape[0] == 300
    found[-1].write_bytes(found[-1].read_bytes()[:1000])  # truncated newest
    with pytest.raises(TrainingError, match="truncated or corrupt.*ckpt_0000000150.pt is intact"):
        resume(run.run_dir, steps=400, progress=False, log=lambda *_: None)
    assert checkpoint.load(found[0])["step"] == 150  # the older one survives


def test_nan_loss_stops_with_a_clear_message(write_spec, tmp_path, monkeypatch):
    from bsn.training.agent import BSACAgent

    real_update = BSACAgent.update
    calls = {"n": 0}

    def poisoned(self, batch, want_metrics=False):
        loss, metrics = real_update(self, batch, want_metrics)
        calls["n"] += 1
        return (loss * float("nan") if calls["n"] > 180 else loss), metrics

    monkeypatch.setattr(BSACAgent, "update", poisoned)
    with pytest.raises(TrainingError, match="NaN or Inf at step 280") as err:
        run_tiny(write_spec, tmp_path, "nan")
    good = checkpoint.checkpoints(tmp_path / "nan" / "checkpoints")
    assert [checkpoint.load(p)["step"] for p in good] == [150]
    # The message names the checkpoint that exists and what a NaN loss comes from, not only the learning rate.
    assert f"The last checkpoint, {good[0]}, is intact" in str(err.value)
    assert "a reward or observation that is NaN, Inf or huge" in str(err.value)
    calls["n"] = -(10**9)  # poisoned from the first update: before any checkpoint
    monkeypatch.setattr(BSACAgent, "update", lambda self, b, want_metrics=False: (torch.tensor(float("nan")), {}))
    with pytest.raises(TrainingError, match="No checkpoint had been saved yet"):
        run_tiny(write_spec, tmp_path, "nan_early")


def test_bad_override_is_refused(write_spec, tmp_path):
    with pytest.raises(TrainingError, match="unknown train field"):
        run_tiny(write_spec, tmp_path, "x", overrides=["train.gama=0.9"])


def test_paper_preset_and_per_node_temperature_train(write_spec, tmp_path):
    run = run_tiny(
        write_spec, tmp_path, "paper", steps=150, overrides=["train.preset=paper", "train.learning_starts=100"]
    )
    rows = read_csv(run.run_dir / "metrics.csv")
    assert "losses/value" in rows[0] and float(rows[-1]["charts/alpha"]) == 1.0  # fixed temperature
    run = run_tiny(write_spec, tmp_path, "pernode", steps=150, overrides=["train.temperature=per_node"])
    last = read_csv(run.run_dir / "metrics.csv")[-1]
    assert last["tactic/hip/alpha"] != last["tactic/knee/alpha"]


@pytest.mark.parametrize("algorithm", ["crossq", "sac"])
def test_learns_inverted_pendulum(tmp_path, algorithm):
    """Real learning: a random policy scores ~6; each algorithm balances the pole (1,000) within 10k steps.

    Threshold: the best evaluation (5 deterministic episodes) up to 10k steps reaches 500.
    Seed 0 here reached 1,000 at 8k steps with SAC; each run takes about 40 s on one thread.
    """
    from conftest import FIXTURES

    result = train(
        FIXTURES / "inverted_pendulum_1p.yaml",
        steps=10_000,
        seed=0,
        run_dir=tmp_path / "ip",
        threads=1,
        progress=False,
        log=lambda *_: None,
        overrides=[f"train.algorithm={algorithm}"],
    )
    best = max(e["mean"] for e in result.evaluations)
    assert result.evaluations[0]["mean"] < 100
    assert best >= 500, [round(e["mean"]) for e in result.evaluations]


def test_package_level_train_is_the_trainer(write_spec, tmp_path):
    import bsn

    result = bsn.train(
        write_spec(TINY, "tiny.yaml"), steps=120, run_dir=tmp_path / "p", threads=1, progress=False, log=lambda *_: None
    )
    assert result.step == 120 and (tmp_path / "p" / "evaluations.csv").is_file()


def test_a_resume_that_cannot_start_changes_nothing(write_spec, tmp_path):
    """A finished run resumed with fewer steps than it has is refused, with config.json, the CSVs and
    the checkpoints as they were; a plain resume still works after, and more steps extend it."""
    done = run_tiny(write_spec, tmp_path, "done")
    files = RunDir(done.run_dir)
    before = {p: p.read_bytes() for p in (files.config_file, files.metrics_file, files.evaluations_file)}
    with pytest.raises(TrainingError, match=r"is at step 300 already: --steps must be at least that, not 200"):
        resume(done.run_dir, steps=200, progress=False, log=lambda *_: None)
    assert {p: p.read_bytes() for p in before} == before
    again = resume(done.run_dir, progress=False, log=lambda *_: None)
    assert again.status == "finished" and again.step == 300
    longer = resume(done.run_dir, steps=400, progress=False, log=lambda *_: None)
    assert longer.step == 400 and [e["step"] for e in longer.evaluations][-2:] == [300, 400]


@pytest.mark.parametrize("signum", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("where", ["the buffer write", "the update"])
def test_a_signal_inside_a_step_stops_between_steps_and_resumes_exactly(
    write_spec, tmp_path, monkeypatch, signum, where
):
    """Ctrl-C or SIGTERM landing mid-step (after the transition is stored but before the step counts,
    or between the critic and the actor step) is held until the step is over: the checkpoint is of a
    state between two steps, and the resumed run equals the run straight through."""
    import os
    import signal

    from bsn.training import update
    from bsn.training.buffer import ReplayBuffer

    straight = run_tiny(write_spec, tmp_path, "straight")
    sent = []

    def send_once():
        if not sent:
            sent.append(1)
            os.kill(os.getpid(), getattr(signal, signum))

    if where == "the buffer write":
        real_add = ReplayBuffer.add

        def add(self, *args):
            real_add(self, *args)
            if self.size == 220:
                send_once()

        monkeypatch.setattr(ReplayBuffer, "add", add)
    else:
        real_critic_step = update.EagerOptimizers.critic_step
        calls = []

        def critic_step(self, objective):
            out = real_critic_step(self, objective)
            calls.append(1)
            if len(calls) == 121:  # the update of step 220 (updates start at step 100)
                send_once()
            return out

        monkeypatch.setattr(update.EagerOptimizers, "critic_step", critic_step)
    previous = signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    # Python's own SIGINT handler, which a shell's background job (`pytest &`, nohup) starts without: SIGINT ignored
    previous_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        stopped = run_tiny(write_spec, tmp_path, "resumed")
    finally:
        signal.signal(signal.SIGTERM, previous)
        signal.signal(signal.SIGINT, previous_int)
    assert sent and stopped.status == "interrupted" and stopped.step == 220
    monkeypatch.undo()
    resumed = resume(tmp_path / "resumed", progress=False, log=lambda *_: None)
    assert resumed.step == 300
    assert rows_without_time(straight.run_dir / "metrics.csv") == rows_without_time(resumed.run_dir / "metrics.csv")
    assert read_csv(straight.run_dir / "evaluations.csv") == read_csv(resumed.run_dir / "evaluations.csv")


def test_a_run_goes_only_into_a_new_or_empty_folder(write_spec, tmp_path):
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("mine")
    with pytest.raises(TrainingError, match="holds other files: give a new or an empty folder"):
        run_tiny(write_spec, tmp_path, "busy")
    assert sorted(p.name for p in busy.iterdir()) == ["notes.txt"]
    (tmp_path / "afile").write_text("")
    with pytest.raises(TrainingError, match="is a file, not a folder"):
        run_tiny(write_spec, tmp_path, "afile")
    (tmp_path / "empty").mkdir()
    assert run_tiny(write_spec, tmp_path, "empty", steps=120).status == "finished"


def test_more_threads_than_cores_warns(write_spec, tmp_path):
    from bsn import machine

    messages = []
    train(
        write_spec(TINY, "tiny.yaml"),
        steps=110,
        run_dir=tmp_path / "t",
        threads=machine.usable_cores() + 1,
        progress=False,
        log=messages.append,
    )
    assert any(m.startswith(f"warning: {machine.usable_cores() + 1} threads on") for m in messages)
    torch.set_num_threads(1)


def test_a_bad_override_is_refused_even_where_an_option_replaces_it(write_spec, tmp_path):
    with pytest.raises(TrainingError, match=r"train.total_steps: Input should be greater than 0 \(got 0\)"):
        train(write_spec(TINY, "tiny.yaml"), steps=110, overrides=["train.total_steps=0"], run_dir=tmp_path / "r")
    assert not (tmp_path / "r").exists()


def lag1_correlation_within_episodes(state: dict, first: int) -> float:
    """Mean over action dimensions of the correlation of consecutive actions, pairs inside one episode
    from transition `first` on (the policy's, after the uniform warm-up)."""
    actions, dones = state["buffer"]["action"][first:], state["buffer"]["done"][first:].flatten()
    same_episode = dones[:-1] == 0
    a, b = actions[:-1][same_episode], actions[1:][same_episode]
    return float(torch.stack([torch.corrcoef(torch.stack([a[:, i], b[:, i]]))[0, 1] for i in range(a.shape[1])]).mean())


def test_red_exploration_noise_makes_the_policys_actions_persist_in_time(write_spec, tmp_path):
    """With the same untrained-ish policy, white noise draws every step's action afresh; red noise
    (beta 2) keeps pushing each joint the same way for many steps. Measured on the buffer's actions."""
    correlation = {}
    for beta in (0, 2):
        run = run_tiny(
            write_spec, tmp_path, f"beta{beta}", steps=300, overrides=[f"train.exploration_noise_beta={beta}"]
        )
        state = checkpoint.load(RunDir(run.run_dir).checkpoints()[-1])
        correlation[beta] = lag1_correlation_within_episodes(state, first=100)
    assert correlation[2] > 0.6 and correlation[2] > correlation[0] + 0.3, correlation


def test_each_episode_starts_its_own_noise_sequences(write_spec, tmp_path, monkeypatch):
    """Colored noise is drawn per episode: when an episode ends the next step's draw is the first of new
    sequences, not the continuation of the last episode's."""
    original = Trainer._env_step
    ends = []

    def check(self):
        original(self)
        if self.episode_length == 0:  # this step ended an episode
            ends.append(self.step)
            assert self.noise._position == 0 and len(self.noise._sequence) == self.noise.length

    monkeypatch.setattr(Trainer, "_env_step", check)
    run_tiny(write_spec, tmp_path, "pink", steps=300, overrides=["train.exploration_noise_beta=1"])
    assert len([s for s in ends if s > 100]) >= 2  # episodes that ended while the policy acted
