"""Imitation and margin objectives as extra SAC loss terms (SPEC §4), each one small module.

All read the rows of the batch marked ``expert`` (D_g at the high level, expert transitions at the low
level) and the forward passes SAC already made (:class:`pear.sac.UpdateContext`):

- :class:`BCTerm`: psi * ||a_E - pi(s_E)||^2 on the deterministic action, optionally Q-filtered (keep rows
  where Q(s, a_E) > Q(s, pi(s)), as the authors' code did);
- :class:`GAILTerm`: a least-squares (LSGAN) discriminator D(s, a) (expert target 1, policy target 0) with
  its own optimizer, and the generator term psi * (D(s_E, pi(s_E)) - 1)^2 on the actor;
- :class:`MarginTerm`: the paper's margin objective on a critic, weight * (E[Q(down)] - E[Q(up)]): it pushes
  Q down on policy-proposed inputs and up on expert ones. Q values are clipped to the reachable range
  [-1/(1-gamma), 0] first, so the term cannot drive them without bound.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.func import functional_call

from pear.sac import LossTerm, UpdateContext, mlp


def _expert_rows(ctx: UpdateContext) -> torch.Tensor:
    return ctx.batch["expert"] > 0.5


class BCTerm(LossTerm):
    """Behaviour cloning on the expert rows, weight psi, optional Q-filter."""

    def __init__(self, psi: float, q_filter: bool = False) -> None:
        super().__init__()
        self.psi, self.q_filter = psi, q_filter

    def loss(self, ctx: UpdateContext) -> tuple[torch.Tensor, dict[str, float]]:
        keep = _expert_rows(ctx)
        if self.q_filter:
            keep = keep & (ctx.q.detach().min(0).values > ctx.q_pi.detach())
        err = (ctx.pi_mean - ctx.batch["a"]).square().sum(-1)
        weight = keep.float()
        bc = (err * weight).sum() / weight.sum().clamp_min(1.0)
        return self.psi * bc, {"bc": bc.item(), "bc_kept": weight.mean().item()}


class GAILTerm(LossTerm):
    """LSGAN discriminator on (state, action) of expert rows vs the policy's action on the same states.

    ``deterministic``: the policy's action is its mean tanh(mu) (default), else a reparameterised sample
    (whose noise can hide the mean's error from the discriminator); ``gp``: weight of a gradient penalty."""

    def __init__(self, x_dim: int, act_dim: int, hidden: tuple[int, ...], psi: float, lr: float,
                 deterministic: bool = True, gp: float = 0.0) -> None:
        super().__init__()
        self.psi, self.deterministic, self.gp = psi, deterministic, gp
        self.disc = mlp(x_dim + act_dim, hidden, 1)
        self.optimizer = torch.optim.Adam(self.disc.parameters(), lr=lr)

    def loss(self, ctx: UpdateContext) -> tuple[torch.Tensor, dict[str, float]]:
        rows = _expert_rows(ctx)
        if not bool(rows.any()):
            return torch.zeros(()), {}
        a_pi = (ctx.pi_mean if self.deterministic else ctx.pi)[rows]
        x, a_e = ctx.batch["x"][rows], ctx.batch["a"][rows]
        d = self.disc(torch.cat([torch.cat([x, a_e], -1), torch.cat([x, a_pi.detach()], -1)])).float().squeeze(-1)
        d_e, d_pi = d.chunk(2)
        loss_d = 0.5 * (d_e - 1.0).square().mean() + 0.5 * d_pi.square().mean()
        if self.gp:  # zero-centred gradient penalty on interpolated actions keeps D smooth (as DAC)
            eps = torch.rand(len(x), 1)
            a_mix = (eps * a_e + (1 - eps) * a_pi.detach()).requires_grad_()
            grad, = torch.autograd.grad(self.disc(torch.cat([x, a_mix], -1)).sum(), a_mix, create_graph=True)
            loss_d = loss_d + self.gp * grad.square().sum(-1).mean()
        frozen = {k: v.detach() for k, v in self.disc.named_parameters()}
        d_gen = functional_call(self.disc, frozen, (torch.cat([x, a_pi], -1),)).float().squeeze(-1)
        loss_g = 0.5 * (d_gen - 1.0).square().mean()
        return loss_d + self.psi * loss_g, {"disc": loss_d.item(), "gen": loss_g.item()}


class MarginTerm(LossTerm):
    """weight * (mean Q(x_down, a_down) - mean Q(x_up, a_up)), inputs prepared by the agent in the batch."""

    def __init__(self, weight: float) -> None:
        super().__init__()
        self.weight = weight

    def loss(self, ctx: UpdateContext) -> tuple[torch.Tensor, dict[str, float]]:
        b = ctx.batch
        if "margin_x_down" not in b:
            return torch.zeros(()), {}
        m = b["margin_x_down"].shape[0]
        q = ctx.sac.critic(torch.cat([b["margin_x_down"], b["margin_x_up"]]),
                           torch.cat([b["margin_a_down"], b["margin_a_up"]]))
        q = q.clamp(ctx.sac.q_low, 0.0)
        q_down, q_up = q[:, :m].mean(), q[:, m:].mean()
        return self.weight * (q_down - q_up), {"margin_gap": (q_up - q_down).item()}


def make_terms(il: str, psi: float, x_dim: int, act_dim: int, *, q_filter: bool, disc_hidden: tuple[int, ...],
               disc_lr: float, margin_weight: float | None, disc_gp: float = 0.0) -> nn.ModuleList:
    """The loss terms of one level: the IL term of ``il`` ("none", "bc", "irl") and optionally the margin."""
    terms: list[LossTerm] = []
    if il == "bc":
        terms.append(BCTerm(psi, q_filter))
    elif il == "irl":
        terms.append(GAILTerm(x_dim, act_dim, disc_hidden, psi, disc_lr, gp=disc_gp))
    elif il != "none":
        raise ValueError(f"unknown il {il!r}")
    if margin_weight is not None:
        terms.append(MarginTerm(margin_weight))
    return nn.ModuleList(terms)
