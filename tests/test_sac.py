"""SAC core, buffers, normaliser and the regularisers on toy problems (seconds, no environment)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pear.learn.buffers import HERBuffer, TransitionSet, mix
from pear.learn.normalizer import Normalizer
from pear.learn.regularizers import BCTerm, GAILTerm, MarginTerm
from pear.learn.sac import SAC, Actor, SACConfig, TwinQ, forward_frozen, mlp

torch.set_num_threads(1)


def test_tanh_gaussian_log_prob_matches_torch_distributions():
    torch.manual_seed(0)
    actor = Actor(5, 3, (16,))
    x = torch.randn(64, 5)
    torch.manual_seed(1)
    a, logp, mean = actor(x)
    mu, log_std = actor.net(x).chunk(2, -1)
    log_std = log_std.clamp(-20, 2)
    base = torch.distributions.Normal(mu, log_std.exp())
    dist = torch.distributions.TransformedDistribution(base, [torch.distributions.TanhTransform(cache_size=1)])
    a_clamped = a.clamp(-1 + 1e-6, 1 - 1e-6)
    np.testing.assert_allclose(logp.detach(), dist.log_prob(a_clamped).sum(-1).detach(), rtol=1e-3, atol=1e-3)
    assert torch.allclose(mean, torch.tanh(mu))
    assert actor.act(x, deterministic=True).equal(torch.tanh(mu))


def test_fused_twin_critics_equal_two_separate_mlps():
    torch.manual_seed(0)
    q = TwinQ(6, (8, 8))
    x, a = torch.randn(10, 4), torch.randn(10, 2)
    out = q(x, a)
    h0 = torch.cat([x, a], -1)
    for k in range(2):
        h = h0
        for i, (w, b) in enumerate(zip(q.weights, q.biases)):
            h = h @ w[k] + b[k]
            if i < len(q.weights) - 1:
                h = torch.relu(h)
        assert torch.allclose(out[k], h.squeeze(-1), atol=1e-5)
    # the pair: the same values at [x, a]; at [x, pi] a gradient to pi and none to the weights
    pi = torch.randn(10, 2, requires_grad=True)
    q_a, q_pi = q.forward_pair(x, a, pi)
    assert torch.allclose(out, q_a, atol=1e-6) and torch.allclose(q(x, pi), q_pi, atol=1e-6)
    q_pi.sum().backward()
    assert pi.grad is not None and all(p.grad is None for p in q.parameters())
    q_a.sum().backward()
    assert all(p.grad is not None for p in q.parameters())


def test_forward_frozen_is_the_net_with_gradients_to_the_input_only():
    torch.manual_seed(0)
    net = mlp(5, (8, 8), 1)
    x = torch.randn(10, 5, requires_grad=True)
    out = forward_frozen(net, x)
    assert torch.equal(out, net(x))
    out.sum().backward()
    assert x.grad is not None and all(p.grad is None for p in net.parameters())


def _batch(n=128, obs=4, act=2, r=-1.0, mask=0.0):
    return {"x": torch.randn(n, obs), "x2": torch.randn(n, obs), "a": torch.rand(n, act) * 2 - 1,
            "r": torch.full((n,), r), "mask": torch.full((n,), mask), "expert": torch.ones(n)}


def test_critic_learns_terminal_reward():
    torch.manual_seed(0)
    sac = SAC(4, 2, SACConfig(hidden=(32, 32), lr=3e-3))
    b = _batch(r=-1.0, mask=0.0)  # every transition terminates with reward -1: Q -> -1
    for _ in range(300):
        sac.update(b)
    assert abs(sac.q_values(b["x"], b["a"]).mean().item() + 1.0) < 0.05


def test_truncation_bootstraps_termination_does_not():
    """Same transitions with mask 1 (a timeout) bootstrap toward -1/(1-gamma); with mask 0 they stay at r."""
    torch.manual_seed(0)
    cfg = SACConfig(hidden=(32, 32), lr=3e-3, gamma=0.5, tau=0.2, alpha=0.0)
    sac_trunc, sac_term = SAC(4, 2, cfg), SAC(4, 2, cfg)
    x = torch.zeros(64, 4)
    base = {"x": x, "x2": x, "a": torch.zeros(64, 2), "r": -torch.ones(64), "expert": torch.zeros(64)}
    for _ in range(400):
        sac_trunc.update({**base, "mask": torch.ones(64)})
        sac_term.update({**base, "mask": torch.zeros(64)})
    q_trunc = sac_trunc.q_values(x[:1], torch.zeros(1, 2)).item()
    q_term = sac_term.q_values(x[:1], torch.zeros(1, 2)).item()
    assert q_term == pytest.approx(-1.0, abs=0.1)
    assert q_trunc == pytest.approx(-2.0, abs=0.25)  # -1 / (1 - 0.5)


def test_buffer_masks_follow_termination_not_timeouts():
    reward = lambda ag, g: -(np.linalg.norm(ag - g, axis=-1) > 0.1).astype(np.float32)
    buf = HERBuffer(100, 1, 1, 1, reward, her_k=0)
    states = np.arange(4, dtype=float)[:, None]
    buf.add_episode(states, states, np.full((3, 1), 3.0), np.zeros((3, 1)), np.array([False, False, True]))
    buf.add_episode(states + 10, states + 10, np.full((3, 1), 13.0), np.zeros((3, 1)), np.zeros(3, bool))
    b = buf.sample(500, np.random.default_rng(0))
    terminal_rows = b["obs"][:, 0] == 2.0
    assert terminal_rows.any() and (b["mask"][terminal_rows] == 0).all()
    assert (b["mask"][~terminal_rows] == 1).all()  # including the timeout at the end of episode 2
    assert not np.isin(b["obs"][:, 0], [3.0, 13.0]).any()  # final states are never transitions
    np.testing.assert_array_equal(b["next_obs"][:, 0], b["obs"][:, 0] + 1)
    np.testing.assert_array_equal(b["r"], np.where(b["obs"][:, 0] % 10 == 2, 0, -1))


def test_her_future_goals_come_from_later_states_of_the_same_episode():
    reward = lambda ag, g: -(np.abs(ag - g)[:, 0] > 0.01).astype(np.float32)
    buf = HERBuffer(40, 1, 1, 1, reward, her_k=4)
    rng = np.random.default_rng(0)
    for e in range(30):  # more than fits: the ring wraps and overwrites
        n = int(rng.integers(2, 8))
        s = 100 * e + np.arange(n + 1, dtype=float)[:, None]
        buf.add_episode(s, s, np.full((n, 1), -1.0), np.zeros((n, 1)), np.zeros(n, bool))
    b = buf.sample(4000, rng)
    relabeled = b["goal"][:, 0] != -1.0
    assert 0.7 < relabeled.mean() < 0.85  # k / (k + 1) = 0.8, minus the few overwritten futures
    g, s = b["goal"][relabeled, 0], b["obs"][relabeled, 0]
    assert (g // 100 == s // 100).all() and (g > s).all()
    np.testing.assert_array_equal(b["r"][relabeled], np.where(g == s + 1, 0.0, -1.0))


def test_mix_marks_expert_rows():
    rng = np.random.default_rng(0)
    expert = TransitionSet(np.ones((5, 2)), np.ones((5, 1)), np.ones((5, 1)), np.ones((5, 2)), np.zeros(5))
    b = mix(expert.sample(3, rng), expert.sample(2, rng))
    np.testing.assert_array_equal(b["expert"], [0, 0, 0, 1, 1])
    assert mix(None, expert.sample(4, rng))["expert"].sum() == 4


def test_normalizer():
    norm = Normalizer(2)
    rows = np.random.default_rng(0).normal([1.0, -3.0], [2.0, 0.0], size=(5000, 2))
    norm.update(rows[:2000])
    norm.update(rows[2000:])
    np.testing.assert_allclose(norm.mean.numpy(), rows.mean(0), atol=1e-4)
    assert norm.std[0].item() == pytest.approx(2.0, rel=0.05) and norm.std[1].item() == pytest.approx(0.01)
    out = norm(torch.tensor([[1e6, -3.0]]))
    assert out[0, 0].item() == 5.0 and out[0, 1].item() == 0.0


def _imitation_gap(term_factory, steps=300, actor_beta1=0.9):
    """Train an actor with only an IL term (rl_scale 0) toward a fixed expert mapping; return the gap."""
    torch.manual_seed(0)
    sac = SAC(3, 2, SACConfig(hidden=(32, 32), lr=3e-3, rl_scale=0.0, actor_beta1=actor_beta1))
    term = term_factory()
    x = torch.randn(256, 3)
    a_e = torch.tanh(x[:, :2] * 1.5)
    batch = {"x": x, "x2": x, "a": a_e, "r": -torch.ones(256), "mask": torch.ones(256), "expert": torch.ones(256)}
    gap = lambda: (sac.actor.act(x, True) - a_e).square().sum(-1).mean().item()
    before = gap()
    for _ in range(steps):
        sac.update(batch, [term])
    return before, gap()


def test_bc_moves_policy_toward_expert():
    before, after = _imitation_gap(lambda: BCTerm(psi=1.0))
    assert after < 0.1 * before


def test_gail_moves_policy_toward_expert():
    before, after = _imitation_gap(lambda: GAILTerm(3, 2, (32, 32), psi=1.0, lr=1e-3), steps=600)
    assert after < 0.5 * before


def test_gan_momentum_setting_imitates_closer():
    """Adam beta1 0.5 on generator (actor) and discriminator damps the GAN's rotation around its
    equilibrium: the same 600 updates end closer to the expert (0.011 vs 0.061 here)."""
    _, default = _imitation_gap(lambda: GAILTerm(3, 2, (32, 32), psi=1.0, lr=1e-3), steps=600)
    _, damped = _imitation_gap(lambda: GAILTerm(3, 2, (32, 32), psi=1.0, lr=1e-3, beta1=0.5), steps=600,
                               actor_beta1=0.5)
    assert damped < 0.5 * default


def test_actor_beta1_is_the_actor_groups_only():
    sac = SAC(3, 2, SACConfig(hidden=(8,), actor_beta1=0.5))
    actor_group, critic_group = sac.optimizer.param_groups
    assert actor_group["betas"] == (0.5, 0.999) and critic_group["betas"] == (0.9, 0.999)
    assert GAILTerm(3, 2, (8,), psi=1.0, lr=1e-3, beta1=0.5).optimizer.param_groups[0]["betas"] == (0.5, 0.999)


def test_actor_average_follows_the_actor_and_is_the_deterministic_one():
    """actor_avg: after every update the averaged weights move by the rate toward the online ones."""
    torch.manual_seed(0)
    plain = SAC(3, 2, SACConfig(hidden=(8,)))
    assert plain.eval_actor is plain.actor and plain.actor_avg is None
    sac = SAC(3, 2, SACConfig(hidden=(8,), actor_avg=0.25))
    expect = [p.detach().clone() for p in sac.actor.parameters()]
    assert all(torch.equal(a, e) for a, e in zip(sac.eval_actor.parameters(), expect))
    batch = {"x": torch.randn(16, 3), "x2": torch.randn(16, 3), "a": torch.rand(16, 2) * 2 - 1,
             "r": -torch.ones(16), "mask": torch.ones(16)}
    for _ in range(3):
        sac.update(batch)
        expect = [e + 0.25 * (p.detach() - e) for e, p in zip(expect, sac.actor.parameters())]
    for a, e, p in zip(sac.eval_actor.parameters(), expect, sac.actor.parameters()):
        torch.testing.assert_close(a, e)
        assert not torch.equal(a, p) and not a.requires_grad
    assert all(p is not q for p in sac.eval_actor.parameters() for q in sac.optimizer.param_groups[0]["params"])


def test_q_filter_keeps_only_rows_where_expert_beats_policy():
    torch.manual_seed(0)
    sac = SAC(3, 2, SACConfig(hidden=(16,)))
    term = BCTerm(psi=1.0, q_filter=True)
    batch = _batch(64, obs=3)
    from pear.learn.sac import UpdateContext
    q = torch.stack([torch.arange(64.0), torch.arange(64.0)])
    ctx = UpdateContext(sac, batch, q, torch.zeros(64, 2), torch.zeros(64, 2), torch.zeros(64), torch.full((64,), 31.5))
    _, logs = term.loss(ctx)
    assert logs["bc_kept"] == pytest.approx(0.5)


def test_margin_term_opens_the_gap_and_stays_bounded():
    torch.manual_seed(0)
    sac = SAC(3, 2, SACConfig(hidden=(32, 32), lr=3e-3, gamma=0.9))
    term = MarginTerm(weight=1.0)
    b = _batch(64, obs=3, mask=1.0)
    b.update(margin_x_down=torch.randn(32, 3) + 2, margin_a_down=torch.zeros(32, 2),
             margin_x_up=torch.randn(32, 3) - 2, margin_a_up=torch.zeros(32, 2))
    gaps = [sac.update(b, [term])["margin_gap"] for _ in range(200)]
    assert gaps[-1] > gaps[0] + 1.0
    assert gaps[-1] <= 1.0 / (1 - 0.9) + 1e-3


def test_bf16_update_runs_and_learns():
    torch.manual_seed(0)
    sac = SAC(4, 2, SACConfig(hidden=(32, 32), lr=3e-3, bf16=True))
    b = _batch(r=-1.0, mask=0.0)
    for _ in range(300):
        logs = sac.update(b)
    assert math.isfinite(logs["loss_q"])
    assert abs(sac.q_values(b["x"], b["a"]).mean().item() + 1.0) < 0.1


def test_buffer_bonus_is_added_whatever_the_goal():
    """hier-neg's penalty rides on the transition, also when HER replaces the goal."""
    reward = lambda ag, g: -(np.abs(ag - g)[:, 0] > 0.01).astype(np.float32)
    buf = HERBuffer(50, 1, 1, 1, reward, her_k=4)
    s = np.arange(5, dtype=float)[:, None]
    buf.add_episode(s, s, np.full((4, 1), 9.0), np.zeros((4, 1)), np.zeros(4, bool), bonus=np.array([0, -1, 0, 0]))
    b = buf.sample(2000, np.random.default_rng(0))
    base = reward(b["next_obs"], b["goal"])
    np.testing.assert_array_equal(b["r"] - base, np.where(b["obs"][:, 0] == 1.0, -1.0, 0.0))


def test_cpu_preset_uses_bf16_only_where_the_cpu_has_it(monkeypatch):
    """bf16 "auto" in the cpu preset resolves to the CPU's native support; paper stays fp32; --set wins."""
    import pear.learn.presets as presets
    import pear.learn.sac
    for native in (True, False):
        monkeypatch.setattr(pear.learn.sac, "native_bf16", lambda: native)
        assert presets.resolve("pear-bc", "pick", "cpu").sac.bf16 is native
        assert presets.resolve("pear-bc", "pick", "cpu", {"bf16": "false"}).sac.bf16 is False
        assert presets.resolve("pear-bc", "pick", "paper").sac.bf16 is False
        assert presets.resolve("pear-bc", "pick", "paper", {"bf16": "auto"}).sac.bf16 is native


def test_cpu_pick_settings_of_the_gail_term_apply_to_irl_runs_only():
    import pear.learn.presets as presets
    irl, bc = presets.resolve("pear-irl", "pick", "cpu"), presets.resolve("pear-bc", "pick", "cpu")
    assert (irl.norm_inputs, irl.imitation.gan_beta1, irl.replay.expert_fraction) == ("demos", 0.5, 0.5)
    assert (bc.norm_inputs, bc.imitation.gan_beta1, bc.replay.expert_fraction, bc.sac.rl_scale) == \
        ("all", 0.9, 0.125, 0.001)
    assert presets.resolve("pear-bc", "pick", "cpu", {"il": "irl"}).norm_inputs == "demos"
    assert presets.resolve("pear-irl", "pick", "cpu", {"norm_inputs": "all"}).norm_inputs == "all"
    assert presets.resolve("pear-irl", "maze", "cpu").norm_inputs == "all"
    assert presets.resolve("pear-irl", "pick", "paper").norm_inputs == "all"
