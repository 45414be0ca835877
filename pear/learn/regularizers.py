"""Imitation and margin objectives as extra SAC loss terms (SPEC §4), each one small module.

All read the rows of the batch marked ``expert`` (D_g at the high level, expert transitions at the low
level) and the forward passes SAC already made (:class:`pear.learn.sac.UpdateContext`):

- :class:`BCTerm`: psi * ||a_E - pi(s_E)||^2 on the deterministic action, optionally Q-filtered (keep rows
  where Q(s, a_E) > Q(s, pi(s)), as the authors' code did);
- :class:`GAILTerm`: a least-squares (LSGAN) discriminator D(s, a) (expert target 1, policy target 0) with
  its own optimizer, and the generator term psi * (D(s_E, pi(s_E)) - 1)^2 on the actor; or, with
  ``negatives="online"`` (DAC), D trained on expert rows vs the batch's online rows, giving the critic's
  reward (:meth:`GAILTerm.reward`) instead of an actor term;
- :class:`MarginTerm`: the paper's margin objective on a critic, weight * (E[Q(down)] - E[Q(up)]): it pushes
  Q down on policy-proposed inputs and up on expert ones. Q values are clipped to the reachable range
  [-1/(1-gamma), 0] first, so the term cannot drive them without bound.
"""

from __future__ import annotations

import torch
from torch import nn

from pear.learn.sac import LossTerm, UpdateContext, forward_frozen, mlp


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
    """LSGAN discriminator on (state, action): expert rows (target 1) vs policy rows (target 0).

    ``negatives="policy"`` (PEAR's IRL regulariser): the policy's action on the expert states, and the
    generator term psi * (D(s_E, pi(s_E)) - 1)^2 on the actor. ``negatives="online"`` (DAC): the batch's
    online (s, a) rows, no actor term; the actor learns from a critic trained on :meth:`reward`.
    ``deterministic``: the policy's action is its mean tanh(mu) (default), else a reparameterised sample
    (whose noise can hide the mean's error from the discriminator); ``gp``: weight of a gradient penalty;
    ``beta1``: Adam's beta1 for D (momentum feeds the GAN's rotation around its equilibrium: 0.5 is the
    usual GAN setting, 0.9 Adam's default)."""

    def __init__(self, x_dim: int, act_dim: int, hidden: tuple[int, ...], psi: float, lr: float,
                 deterministic: bool = True, gp: float = 0.0, negatives: str = "policy", beta1: float = 0.9) -> None:
        super().__init__()
        if negatives not in ("policy", "online"):
            raise ValueError(f"unknown negatives {negatives!r}")
        self.psi, self.deterministic, self.gp, self.negatives = psi, deterministic, gp, negatives
        self.disc = mlp(x_dim + act_dim, hidden, 1)
        self.optimizer = torch.optim.Adam(self.disc.parameters(), lr=lr, betas=(beta1, 0.999), fused=True)

    @torch.no_grad()
    def reward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """DAC's reward clamp(D(s, a), 0, 1) - 1: in [-1, 0] like the sparse env reward, so the critic's
        target clipping to [-1/(1-gamma), 0] still holds; 0 where D takes the row for an expert's."""
        return self.disc(torch.cat([x, a], -1)).float().squeeze(-1).clamp(0.0, 1.0) - 1.0

    def _penalty(self, x_e: torch.Tensor, a_e: torch.Tensor, x_n: torch.Tensor, a_n: torch.Tensor) -> torch.Tensor:
        """Zero-centred gradient penalty at interpolates of paired expert and negative rows (DAC's is the
        one-centred WGAN-GP); only inputs that differ are interpolated (actions alone for shared states)."""
        eps = torch.rand(len(x_e), 1, device=x_e.device)
        a_mix = (eps * a_e + (1 - eps) * a_n).requires_grad_()
        x_mix = x_e if x_n is x_e else (eps * x_e + (1 - eps) * x_n).requires_grad_()
        inputs = [a_mix] if x_mix is x_e else [x_mix, a_mix]
        grads = torch.autograd.grad(self.disc(torch.cat([x_mix, a_mix], -1)).sum(), inputs, create_graph=True)
        return sum(g.square().sum(-1) for g in grads).mean()

    def loss(self, ctx: UpdateContext) -> tuple[torch.Tensor, dict[str, float]]:
        rows = _expert_rows(ctx)
        if self.negatives == "online":
            return self._online_loss(ctx, rows)
        if not bool(rows.any()):
            return torch.zeros(()), {}
        a_pi = (ctx.pi_mean if self.deterministic else ctx.pi)[rows]
        x, a_e = ctx.batch["x"][rows], ctx.batch["a"][rows]
        d = self.disc(torch.cat([torch.cat([x, a_e], -1), torch.cat([x, a_pi.detach()], -1)])).float().squeeze(-1)
        d_e, d_pi = d.chunk(2)
        loss_d = 0.5 * (d_e - 1.0).square().mean() + 0.5 * d_pi.square().mean()
        if self.gp:  # keeps D smooth
            loss_d = loss_d + self.gp * self._penalty(x, a_e, x, a_pi.detach())
        d_gen = forward_frozen(self.disc, torch.cat([x, a_pi], -1)).float().squeeze(-1)
        loss_g = 0.5 * (d_gen - 1.0).square().mean()
        mse = (ctx.pi_mean[rows].detach() - a_e).square().sum(-1).mean()  # how close imitation is (as BC's "bc")
        return loss_d + self.psi * loss_g, {"disc": loss_d.item(), "gen": loss_g.item(), "il_mse": mse.item()}

    def _online_loss(self, ctx: UpdateContext, rows: torch.Tensor) -> tuple[torch.Tensor, dict[str, float]]:
        """DAC: expert rows vs online rows of the same batch; logs the mean reward the critic got."""
        if not bool(rows.any()) or bool(rows.all()):
            return torch.zeros(()), {}
        x, a = ctx.batch["x"], ctx.batch["a"]
        d = self.disc(torch.cat([x, a], -1)).float().squeeze(-1)
        loss_d = 0.5 * (d[rows] - 1.0).square().mean() + 0.5 * d[~rows].square().mean()
        if self.gp:
            n = int(min(rows.sum().item(), (~rows).sum().item()))
            loss_d = loss_d + self.gp * self._penalty(x[rows][:n], a[rows][:n], x[~rows][:n], a[~rows][:n])
        return loss_d, {"disc": loss_d.item(), "disc_reward": ctx.batch["r"].mean().item()}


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
               disc_lr: float, margin_weight: float | None, disc_gp: float = 0.0,
               disc_negatives: str = "policy", disc_beta1: float = 0.9) -> nn.ModuleList:
    """The loss terms of one level: the IL term of ``il`` ("none", "bc", "irl") and optionally the margin;
    ``disc_negatives`` is the GAIL discriminator's negative rows ("online" = DAC's reward discriminator)."""
    terms: list[LossTerm] = []
    if il == "bc":
        terms.append(BCTerm(psi, q_filter))
    elif il == "irl":
        terms.append(GAILTerm(x_dim, act_dim, disc_hidden, psi, disc_lr, gp=disc_gp, negatives=disc_negatives,
                              beta1=disc_beta1))
    elif il != "none":
        raise ValueError(f"unknown il {il!r}")
    if margin_weight is not None:
        terms.append(MarginTerm(margin_weight))
    return nn.ModuleList(terms)
