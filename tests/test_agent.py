"""The update step: the shared actor+temperature optimiser, old checkpoints, mixed precision."""

import copy

import pytest
import torch

import bsn
from bsn.training import losses
from bsn.training.agent import BSACAgent
from bsn.training.buffer import Batch
from conftest import SPECS, broken_toolchain

OBS_DIM = 11


def make_agent(spec_name: str = "hopper_3p", trunk: str = "separate", hidden: int = 32, **train) -> BSACAgent:
    spec = bsn.load_spec(SPECS / f"{spec_name}.yaml")
    spec.policy.hidden = [hidden, hidden]
    spec.policy.trunk = trunk
    spec.train.critic_hidden = [hidden, hidden]
    for key, value in train.items():
        setattr(spec.train, key, value)
    if spec.train.algorithm == "crossq":  # validated, so the algorithm's defaults (policy delay, betas) apply
        spec.train = type(spec.train).model_validate({**train, "critic_hidden": [hidden, hidden]})
    torch.manual_seed(0)
    return BSACAgent(bsn.resolve(spec), OBS_DIM, spec.policy, spec.train)


def batches(n: int, action_dim: int = 3, size: int = 64) -> list[Batch]:
    g = torch.Generator().manual_seed(1)
    return [
        Batch(
            torch.randn(size, OBS_DIM, generator=g),
            torch.rand(size, action_dim, generator=g) * 2 - 1,
            torch.randn(size, generator=g),
            torch.randn(size, OBS_DIM, generator=g),
            (torch.rand(size, generator=g) < 0.1).float(),
        )
        for _ in range(n)
    ]


def reference_update(agent: BSACAgent, actor_opt, alpha_opt, batch: Batch) -> None:
    """The textbook SAC order with three optimisers: critic, then actor, then temperature."""
    cfg, alpha = agent.cfg, agent.alpha
    target = losses.q_target(batch, agent.actor, agent.critic_target, alpha, cfg.gamma, cfg.reward_scale, cfg.entropy)
    q_loss, _ = losses.critic_loss(agent.critic, batch, target)
    agent.critic_opt.zero_grad()
    q_loss.backward()
    agent.critic_opt.step()
    agent.critic.requires_grad_(False)
    pi = agent.actor(batch.obs)
    a_loss = losses.actor_loss(pi, agent.critic(batch.obs, pi.action).min(0).values, alpha, cfg.entropy)
    actor_opt.zero_grad()
    a_loss.backward()
    actor_opt.step()
    agent.critic.requires_grad_(True)
    t_loss = losses.temperature_loss(agent.log_alpha, pi.node_log_prob, agent.target_entropy)
    alpha_opt.zero_grad()
    t_loss.backward()
    alpha_opt.step()
    with torch.no_grad():
        torch._foreach_lerp_(list(agent.critic_target.parameters()), list(agent.critic.parameters()), cfg.tau)


@pytest.mark.parametrize("temperature", ["shared", "per_node"])
def test_one_optimiser_for_actor_and_temperature_equals_two(temperature):
    agent = make_agent(temperature=temperature, alpha_lr=1e-2)
    ref = copy.deepcopy(agent)
    ref.critic_opt = torch.optim.Adam(ref.critic.parameters(), lr=ref.cfg.critic_lr)
    actor_opt = torch.optim.Adam(ref.actor.parameters(), lr=ref.cfg.actor_lr)
    alpha_opt = torch.optim.Adam([ref.log_alpha], lr=ref.cfg.alpha_lr)
    for batch in batches(5):
        torch.manual_seed(7)
        agent.update(batch)
        torch.manual_seed(7)
        reference_update(ref, actor_opt, alpha_opt, batch)
    assert not torch.equal(agent.log_alpha, make_agent(temperature=temperature).log_alpha)  # alpha moved
    for (name, p), q in zip(agent.named_parameters(), ref.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6, msg=name)


def test_checkpoint_with_a_separate_temperature_optimiser_still_resumes():
    agent = make_agent(alpha_lr=1e-2)
    for batch in batches(3):
        agent.update(batch)
    state = copy.deepcopy(agent.training_state())  # as if read from disk: no tensors shared with `agent`
    # The layout written before the temperature joined the actor's optimiser.
    actor_state = state["actor_opt"]
    n_actor = len(list(agent.actor.parameters()))
    old = dict(state)
    old["actor_opt"] = {
        "state": {k: v for k, v in actor_state["state"].items() if k < n_actor},
        "param_groups": [{**actor_state["param_groups"][0]}],
    }
    old["alpha_opt"] = {
        "state": {0: actor_state["state"][n_actor]},
        "param_groups": [{**actor_state["param_groups"][1], "params": [0]}],
    }
    restored = make_agent(alpha_lr=1e-2)
    restored.load_training_state(old)
    after = batches(2)
    for batch in after:
        torch.manual_seed(3)
        agent.update(batch)
        torch.manual_seed(3)
        restored.update(batch)
    for p, q in zip(agent.parameters(), restored.parameters(), strict=True):
        assert torch.equal(p, q)


@pytest.mark.parametrize("trunk", ["separate", "shared"])
def test_bfloat16_matmuls_track_float32_and_keep_float32_weights(trunk):
    # 64 wide: narrower layers stay float32 under bf16 (networks.LOW_PRECISION_MIN_WIDTH)
    fp32 = make_agent("walker2d_5p", trunk, hidden=64)
    bf16 = make_agent("walker2d_5p", trunk, hidden=64, precision="bfloat16")
    bf16.load_state_dict(fp32.state_dict())
    obs = torch.randn(256, OBS_DIM, generator=torch.Generator().manual_seed(2))
    noise = torch.randn(256, 6, generator=torch.Generator().manual_seed(3))
    with torch.no_grad():
        a32, a16 = fp32.actor(obs, noise=noise), bf16.actor(obs, noise=noise)
        q32, q16 = fp32.critic(obs, a32.action), bf16.critic(obs, a32.action)
    # bf16 keeps 8 mantissa bits: agreement to about 1e-2, and not bit-for-bit (the path is really taken).
    assert not torch.equal(a32.log_prob, a16.log_prob)
    torch.testing.assert_close(a16.action, a32.action, atol=2e-2, rtol=0)
    torch.testing.assert_close(a16.log_prob, a32.log_prob, atol=0.1, rtol=2e-2)
    torch.testing.assert_close(q16, q32, atol=2e-2, rtol=2e-2)
    assert q16.dtype == a16.log_prob.dtype == torch.float32
    # Acting ignores bf16: the same float32 actions as the float32 agent's, bit for bit.
    assert torch.equal(bf16.actor.act(obs[:4]), fp32.actor.act(obs[:4]))
    torch.manual_seed(5)
    sampled16 = bf16.actor.act(obs[:4], deterministic=False)
    torch.manual_seed(5)
    assert torch.equal(sampled16, fp32.actor.act(obs[:4], deterministic=False))
    for batch in batches(3, action_dim=6):
        check, _ = bf16.update(batch)
        assert torch.isfinite(check)
    assert all(p.dtype == torch.float32 for p in bf16.state_dict().values() if p.is_floating_point())
    assert all(v.dtype == torch.float32 for s in bf16.actor_opt.state.values() for v in s.values())


COMPILE_CASES = {
    # the authors' order (actor step first, every target taken before either step) with a V network
    "hopper_3p-actor-first": (
        "hopper_3p",
        "separate",
        {"value_network": True, "alpha": 1.0, "entropy": "mean", "update_order": "actor_first"},
        1e-5,
    ),
    # a branching BSN: two levels of several tactics each (batched levels, parent conditioning)
    "walker2d_5p": ("walker2d_5p", "separate", {}, 1e-5),
    # the paper preset (V network, fixed temperature, mean aggregation) with the shared encoder
    "hopper_3p-paper-shared": (
        "hopper_3p",
        "shared",
        {"value_network": True, "alpha": 1.0, "entropy": "mean", "reward_scale": 2.0},
        1e-5,
    ),
    # per-tactic temperatures with bf16 matmuls (compiled casts fuse differently: bf16 tolerance)
    # (64 wide: narrower layers stay float32 under bf16)
    "walker2d_5p-per_node-bf16": (
        "walker2d_5p",
        "separate",
        {"temperature": "per_node", "precision": "bfloat16", "hidden": 64},
        2e-2,
    ),
    # bf16 in the shared encoder's feature layer and the heads reading it
    "walker2d_5p-shared-bf16": ("walker2d_5p", "shared", {"precision": "bfloat16", "hidden": 64}, 2e-2),
    # CrossQ: batch-renormalised critics (running statistics are buffers the graph updates; the renorm
    # correction from the second pass on), the policy delay (two graphs: with and without the actor step)
    "walker2d_5p-crossq": (
        "walker2d_5p",
        "separate",
        {"algorithm": "crossq", "batch_renorm": {"warmup_steps": 1}},
        1e-5,
    ),
}


def critic_weight(agent: BSACAgent) -> torch.Tensor:
    """The critics' first hidden-layer weight, whichever critic class the algorithm uses."""
    return agent.critic.weights[0] if agent.cfg.algorithm == "crossq" else agent.critic.net.weights[0]


@pytest.mark.parametrize("case", COMPILE_CASES)
def test_compiled_update_equals_eager(case):
    """train.compile runs the same arithmetic and the same random draws as eager mode."""
    from torch._dynamo.utils import counters

    spec_name, trunk, train, tol = COMPILE_CASES[case]
    action_dim = 3 if spec_name == "hopper_3p" else 6
    eager = make_agent(spec_name, trunk, alpha_lr=1e-2, **train)
    compiled = make_agent(spec_name, trunk, alpha_lr=1e-2, compile=True, **train)
    compiled.load_state_dict(eager.state_dict())
    graphs_before = counters["stats"]["unique_graphs"]
    crossq = train.get("algorithm") == "crossq"
    updates, restart = (7, 3) if crossq else (3, 1)  # CrossQ: actor steps at the third and sixth
    for i, batch in enumerate(batches(updates, action_dim=action_dim)):
        if i == restart:  # one parameter restarts its Adam history: its step count differs from its group's
            for agent in (eager, compiled):
                state = agent.actor_opt.state[next(agent.actor.parameters())]
                for key in ("step", "exp_avg", "exp_avg_sq"):
                    state[key].zero_()
        torch.manual_seed(5)
        check_e, metrics_e = eager.update(batch, want_metrics=True)
        torch.manual_seed(5)
        check_c, metrics_c = compiled.update(batch, want_metrics=True)
        torch.testing.assert_close(check_c, check_e, rtol=tol, atol=tol)
        assert metrics_c.keys() == metrics_e.keys()
    assert counters["stats"]["unique_graphs"] >= graphs_before + 1  # the update really compiled (one graph)
    assert compiled.compile_error is None
    for (name, p), q in zip(compiled.named_parameters(), eager.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=tol, atol=tol, msg=name)
    for (name, b), c in zip(compiled.named_buffers(), eager.buffers(), strict=True):
        torch.testing.assert_close(b, c, rtol=tol, atol=tol, msg=name)  # CrossQ's running statistics
    assert not torch.equal(critic_weight(eager), critic_weight(make_agent(spec_name, trunk, **train)))
    # A copy of a compiled agent trains itself, not the original.
    twin, before = copy.deepcopy(compiled), copy.deepcopy(compiled.state_dict())
    twin.update(batches(1, action_dim=action_dim)[0])
    assert all(torch.equal(v, before[k]) for k, v in compiled.state_dict().items())
    assert not torch.equal(critic_weight(twin), critic_weight(compiled))


def test_compiled_and_eager_runs_resume_each_other():
    """The compiled update keeps its optimiser state in the agent's torch.optim.Adam objects, so a
    checkpoint of a compiled run resumes eagerly (and back) with the same Adam moments and steps."""
    eager, compiled = make_agent("walker2d_5p", alpha_lr=1e-2), make_agent("walker2d_5p", alpha_lr=1e-2, compile=True)
    compiled.load_state_dict(eager.state_dict())
    data = batches(4, action_dim=6)
    for i, batch in enumerate(data[:2]):
        torch.manual_seed(i)
        eager.update(batch)
        torch.manual_seed(i)
        compiled.update(batch)
    # Swap: each continues from the other's training state.
    from_compiled, from_eager = (
        make_agent("walker2d_5p", alpha_lr=1e-2),
        make_agent("walker2d_5p", alpha_lr=1e-2, compile=True),
    )
    from_compiled.load_training_state(copy.deepcopy(compiled.training_state()))
    from_eager.load_training_state(copy.deepcopy(eager.training_state()))
    steps = [s["step"].item() for s in from_compiled.actor_opt.state.values()]
    assert steps and set(steps) == {2.0}
    for i, batch in enumerate(data[2:]):
        torch.manual_seed(10 + i)
        from_compiled.update(batch)
        torch.manual_seed(10 + i)
        from_eager.update(batch)
    for (name, p), q in zip(from_compiled.named_parameters(), from_eager.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-5, msg=name)
    for opt_a, opt_b in (
        (from_compiled.actor_opt, from_eager.actor_opt),
        (from_compiled.critic_opt, from_eager.critic_opt),
    ):
        for sa, sb in zip(opt_a.state.values(), opt_b.state.values(), strict=True):
            assert sa["step"].item() == sb["step"].item() == 4.0
            torch.testing.assert_close(sa["exp_avg"], sb["exp_avg"], rtol=1e-4, atol=1e-7)
            torch.testing.assert_close(sa["exp_avg_sq"], sb["exp_avg_sq"], rtol=1e-4, atol=1e-9)
    assert compiled.compile_error is None and from_eager.compile_error is None and from_eager.compiled_once


def test_a_failed_compilation_falls_back_to_the_eager_update(monkeypatch):
    from bsn.training import update

    monkeypatch.setattr(update, "compiled", broken_toolchain)
    eager, compiled = make_agent("hopper_3p"), make_agent("hopper_3p", compile=True)
    compiled.load_state_dict(eager.state_dict())
    for batch in batches(2):
        torch.manual_seed(1)
        check_e, _ = eager.update(batch)
        torch.manual_seed(1)
        check_c, _ = compiled.update(batch)
        assert torch.equal(check_c, check_e)
    assert compiled.compile_error.startswith("InvalidCxxCompiler: No working C++ compiler found")


def test_a_graph_break_is_an_error_not_a_fallback(monkeypatch):
    """Only a failing compiler backend falls back; anything else dynamo raises is a bsn bug."""
    from torch._dynamo.exc import Unsupported

    from bsn.training import update

    def graph_break(*args):
        raise Unsupported("a graph break in the update")

    monkeypatch.setattr(update, "compiled", lambda device="cpu": graph_break)
    with pytest.raises(Unsupported):
        make_agent("hopper_3p", compile=True).update(batches(1)[0])


def test_fused_adam_step_equals_torch_adam_and_survives_a_reload():
    """bsn's eager step (torch's fused kernel on lists read from the optimiser) is torch.optim.Adam.step()."""
    fast, ref = make_agent("walker2d_5p", alpha_lr=1e-2), make_agent("walker2d_5p", alpha_lr=1e-2)
    ref.eager_optimizers._step = lambda opt: opt.step()  # torch's own path
    data = batches(4, action_dim=6)
    for i, batch in enumerate(data):
        if i == 2:  # a checkpoint round trip swaps the optimiser state tensors the cached lists point at
            fast.load_training_state(copy.deepcopy(fast.training_state()))
        torch.manual_seed(i)
        fast.update(batch)
        torch.manual_seed(i)
        ref.update(batch)
    for (name, p), q in zip(fast.named_parameters(), ref.parameters(), strict=True):
        assert torch.equal(p, q), name
    for opt_fast, opt_ref in ((fast.actor_opt, ref.actor_opt), (fast.critic_opt, ref.critic_opt)):
        states_fast, states_ref = opt_fast.state_dict()["state"], opt_ref.state_dict()["state"]
        assert states_fast.keys() == states_ref.keys() and states_fast
        for k in states_ref:
            for name in ("step", "exp_avg", "exp_avg_sq"):
                assert torch.equal(states_fast[k][name], states_ref[k][name]), (k, name)


@pytest.mark.parametrize("preset", ["sac", "paper"])
def test_update_metrics_are_exactly_the_named_columns(preset):
    """metrics.csv's header comes from `metric_names`; the update returns exactly those names."""
    agent = make_agent("walker2d_5p", preset=preset, value_network=preset == "paper")
    _, metrics = agent.update(batches(1, action_dim=6)[0], want_metrics=True)
    assert list(metrics) == [n for n in agent.metric_names() if n in metrics]
    assert set(metrics) == set(agent.metric_names())
    assert ("losses/value" in metrics) == (preset == "paper")
    assert all(f"tactic/{t}/entropy" in metrics for t in agent.actor.graph.order)


def test_actor_first_trains_the_actor_against_the_critics_before_their_step():
    """update_order: actor_first (the authors' code) equals critics_first with critics that do not move."""
    paper = {"value_network": True, "alpha": 1.0, "entropy": "mean"}
    first = make_agent("hopper_3p", update_order="actor_first", **paper)
    frozen = make_agent("hopper_3p", update_order="critics_first", critic_lr=1e-30, **paper)
    moving = make_agent("hopper_3p", update_order="critics_first", **paper)
    batch = batches(1)[0]
    for agent in (first, frozen, moving):
        torch.manual_seed(7)
        agent.update(batch)
    for (name, p), q in zip(first.actor.named_parameters(), frozen.actor.parameters(), strict=True):
        assert torch.allclose(p, q, atol=1e-7), name
    assert not all(torch.equal(p, r) for p, r in zip(first.actor.parameters(), moving.actor.parameters(), strict=True))
    # and the critics still take their step, from the same targets
    for p, r in zip(first.critic.parameters(), moving.critic.parameters(), strict=True):
        assert torch.allclose(p, r, atol=1e-7)
