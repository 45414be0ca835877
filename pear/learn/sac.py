"""Goal-conditioned Soft Actor-Critic: tanh-Gaussian actor, fused twin critics, one backward per update.

Read top to bottom: the config, the two networks, then :class:`SAC` with one method per loss. Extra
objectives (BC, GAIL, margin) are :class:`LossTerm` objects passed to :meth:`SAC.update`; they read
the forward passes SAC already made (an :class:`UpdateContext`) and add their loss to the same backward
pass, so a regulariser never subclasses SAC or the trainer.

Speed (SPEC §7): the twin critics are one batched matmul chain (``baddbmm`` over a leading head axis);
the actor loss evaluates the critic with *detached* weights, so no critic weight gradient is computed
and thrown away; critic, actor and temperature are stepped from a single ``backward()``; targets are
updated with one fused ``_foreach_lerp_``; ReLUs run in place (about 10% here). Optional bf16 autocast
uses the CPU's AMX/AVX512-BF16 units.
"""

from __future__ import annotations

import copy
import functools
import math
from contextlib import nullcontext
from dataclasses import dataclass, field
from typing import Sequence

import torch
import torch.nn.functional as F
from torch import nn


@dataclass
class SACConfig:
    """SAC's settings; each field's metadata holds its help and its bounds (``ge`` >=, ``gt`` >, ``le`` <=,
    ``lt`` <; for ``hidden`` each width), checked by ``pear.learn.config.TrainConfig.from_dict``."""

    hidden: tuple[int, ...] = field(default=(256, 256), metadata={"help": "hidden layer widths of actor and critics",
                                                                      "ge": 1, "le": 65536})
    lr: float = field(default=1e-3, metadata={"help": "Adam learning rate (actor, critics, temperature)",
                                                     "gt": 0, "le": 1})
    gamma: float = field(default=0.98, metadata={"help": "discount factor", "gt": 0, "lt": 1})
    tau: float = field(default=0.05, metadata={"help": "target update rate per update (authors: 0.2 = polyak 0.8)",
                                                      "gt": 0, "le": 1})
    alpha: float = field(default=0.05, metadata={"help": "entropy temperature (initial value when tuned)",
                                                        "ge": 0})
    autotune: bool = field(default=False, metadata={"help": "tune alpha toward target_entropy (else fixed)"})
    target_entropy: float | None = field(default=None, metadata={"help": "tuning target; None = -action_dim"})
    clip_target: bool = field(default=True, metadata={"help": "clip TD targets to [q_low, 0] (sparse -1/0 rewards)"})
    q_low: float | None = field(default=None, metadata={"help": "lower bound of the clipped targets; None = -1/(1-gamma) "
                                                                "(HAC's high level: -c)",
                                                                "lt": 0})
    rl_scale: float = field(default=1.0, metadata={"help": "weight of the RL actor loss (authors: 0.001 with psi 0.005)",
                                                          "ge": 0})
    q_normalize: bool = field(default=False, metadata={"help": "divide the RL actor loss by mean |Q| (TD3+BC style), so "
                                                           "its weight against the IL terms stays fixed as Q grows"})
    action_l2: float = field(default=0.0, metadata={"help": "weight of the mean squared action penalty on the actor",
                                                           "ge": 0})
    actor_beta1: float = field(default=0.9, metadata={"help": "Adam beta1 of the actor (0.5 where it is a GAN's generator)",
                                                             "ge": 0, "lt": 1})
    bf16: bool = field(default=False, metadata={"help": "bf16 autocast for forward passes (CPU AMX/AVX512-BF16)"})
    actor_avg: float = field(default=0.0, metadata={"help": "rate of a Polyak average of the actor's weights, moved "
                                                           "after every update, that acts wherever the agent acts "
                                                           "deterministically (evaluation); 0 = the online actor",
                                                           "ge": 0, "le": 1})


@functools.lru_cache(maxsize=1)
def native_bf16() -> bool:
    """Whether this CPU multiplies bf16 natively (AMX or AVX512-BF16, from /proc/cpuinfo's flags): there
    bf16 autocast is faster (SPEC §7: 1.6x at 2x256), elsewhere it is emulated and slower, so the cpu preset
    turns it on only here."""
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line.split(":", 1)[1].split() for line in f if line.startswith("flags")), [])
    except OSError:
        return False
    return "amx_bf16" in flags or "avx512_bf16" in flags


def _linear_init(w: torch.Tensor, b: torch.Tensor, fan_in: int) -> None:
    """nn.Linear's default initialisation, for the fused critic weights."""
    bound = 1.0 / math.sqrt(fan_in)
    nn.init.uniform_(w, -bound, bound)
    nn.init.uniform_(b, -bound, bound)


def mlp(in_dim: int, hidden: Sequence[int], out_dim: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(in_dim, h), nn.ReLU(inplace=True)]  # in place: Linear's backward needs no output
        in_dim = h
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


def forward_frozen(net: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """``net(x)`` through detached weights, so gradients reach ``x`` only (a generator's pass through its
    discriminator); the same ops as ``net(x)``, without ``functional_call``'s parameter swap (half its time)."""
    for layer in net:
        x = F.linear(x, layer.weight.detach(), layer.bias.detach()) if isinstance(layer, nn.Linear) else layer(x)
    return x


class Actor(nn.Module):
    """tanh-squashed diagonal Gaussian; returns (sampled action, log-prob, deterministic action)."""

    def __init__(self, in_dim: int, act_dim: int, hidden: Sequence[int]) -> None:
        super().__init__()
        self.net = mlp(in_dim, hidden, 2 * act_dim)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        mu, log_std = self.net(x).float().chunk(2, dim=-1)
        log_std = log_std.clamp(-20.0, 2.0)
        eps = torch.randn_like(mu)
        u = mu + log_std.exp() * eps
        # log N(u; mu, std) minus log|d tanh(u)/du| = 2 (log 2 - u - softplus(-2u)), summed over dims
        logp = (-0.5 * eps.square() - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        logp = logp - (2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))).sum(-1)
        return torch.tanh(u), logp, torch.tanh(mu)

    @torch.no_grad()
    def act(self, x: torch.Tensor, deterministic: bool) -> torch.Tensor:
        if deterministic:
            return torch.tanh(self.net(x).float().chunk(2, dim=-1)[0])
        return self(x)[0]


class TwinQ(nn.Module):
    """n critics evaluated as one batched matmul chain: weights (n, in, out), output (n, B)."""

    def __init__(self, in_dim: int, hidden: Sequence[int], n: int = 2) -> None:
        super().__init__()
        dims = [in_dim, *hidden, 1]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for i, o in zip(dims[:-1], dims[1:]):
            w, b = torch.empty(n, i, o), torch.empty(n, 1, o)
            _linear_init(w, b, i)
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(b))
        self.n = n

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """Q values (n, B) of the inputs [x, a]."""
        return self._rest(self._first(x, a), list(self.weights), list(self.biases))

    def forward_pair(self, x: torch.Tensor, a: torch.Tensor, pi: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Q values (n, B) at [x, a] and, with the weights detached (a gradient to ``pi`` only), at [x, pi]:
        SAC's critic and actor losses on the same states. The first layer at [x, pi] is the one at [x, a]
        plus the action columns' product with pi - a, so its product with x, most of the input, is computed
        once, and the actor loss's backward computes no input gradient for it."""
        ws, bs = list(self.weights), list(self.biases)
        h = self._first(x, a)
        k = ws[0].shape[1] - a.shape[-1]
        h_pi = torch.baddbmm(h.detach(), (pi - a).expand(self.n, *pi.shape), ws[0][:, k:].detach())
        return self._rest(h, ws, bs), self._rest(h_pi, [w.detach() for w in ws], [b.detach() for b in bs])

    def _first(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """The first layer's pre-activation (n, B, H): the input broadcast over heads, one baddbmm with the
        bias fused and a contiguous result (side-by-side weights and a transpose cost a (n, B, H) copy)."""
        h = torch.cat([x, a], dim=-1)
        return torch.baddbmm(self.biases[0], h.expand(self.n, *h.shape), self.weights[0])

    def _rest(self, h: torch.Tensor, ws: Sequence[torch.Tensor], bs: Sequence[torch.Tensor]) -> torch.Tensor:
        """The layers after the first, from its pre-activation ``h`` (changed in place)."""
        for w, b in zip(ws[1:], bs[1:]):
            h = torch.baddbmm(b, h.relu_(), w)  # in place: the add/baddbmm backward needs no output
        return h.squeeze(-1).float()

    def forward_shared(self, x_shared: torch.Tensor, rows: torch.Tensor, x_own: torch.Tensor,
                       a: torch.Tensor) -> torch.Tensor:
        """Q values (n, N) of the inputs [x_shared[rows], x_own, a] without building them: the first layer's
        product with the shared columns is computed once per row of ``x_shared`` (relabeling scores many
        candidate subgoals from one start state, whose observation is most of the input)."""
        ws, bs = list(self.weights), list(self.biases)  # (slicing a ParameterList builds a new module)
        k, own = x_shared.shape[-1], torch.cat([x_own, a], dim=-1)
        h = torch.baddbmm(bs[0], own.expand(self.n, *own.shape), ws[0][:, k:])
        h = h.add_(torch.bmm(x_shared.expand(self.n, *x_shared.shape), ws[0][:, :k]).index_select(1, rows))
        return self._rest(h, ws, bs)


@dataclass
class UpdateContext:
    """The forward passes of one SAC update, shared with the extra loss terms."""

    sac: "SAC"
    batch: dict[str, torch.Tensor]
    q: torch.Tensor        # (n, B) online critics on the batch actions (with grad)
    pi: torch.Tensor       # (B, A) reparameterised sample (grad to actor)
    pi_mean: torch.Tensor  # (B, A) deterministic action tanh(mu) (grad to actor)
    logp: torch.Tensor     # (B,)
    q_pi: torch.Tensor     # (B,) min over critics at pi, critic weights detached (grad to actor only)


class LossTerm(nn.Module):
    """An extra objective added to SAC's losses; may own parameters (and then its own optimizer)."""

    optimizer: torch.optim.Optimizer | None = None

    def loss(self, ctx: UpdateContext) -> tuple[torch.Tensor, dict[str, float]]:
        raise NotImplementedError


class SAC(nn.Module):
    """Actor, twin critics with targets, temperature; :meth:`update` does one gradient step of all."""

    def __init__(self, obs_dim: int, act_dim: int, cfg: SACConfig, device: torch.device | str = "cpu") -> None:
        super().__init__()
        self.cfg, self.device = cfg, torch.device(device)
        self.actor = Actor(obs_dim, act_dim, cfg.hidden)
        self.critic = TwinQ(obs_dim + act_dim, cfg.hidden)
        self.critic_target = TwinQ(obs_dim + act_dim, cfg.hidden)
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.critic_target.requires_grad_(False)
        # the deterministic policy can swing from one update to the next (docs/learning.md, actor_avg); a slow
        # average of its weights acts instead, as the EMA generator of GAN practice
        self.actor_avg = copy.deepcopy(self.actor).requires_grad_(False) if cfg.actor_avg > 0 else None
        self.log_alpha = nn.Parameter(torch.tensor(math.log(cfg.alpha) if cfg.alpha > 0 else -math.inf),
                                      requires_grad=cfg.autotune)
        self.target_entropy = cfg.target_entropy if cfg.target_entropy is not None else -float(act_dim)
        self.to(self.device)  # before the optimiser: fused Adam keeps its state where the parameters are
        groups = [{"params": self.actor.parameters(), "betas": (cfg.actor_beta1, 0.999)},
                  {"params": self.critic.parameters()}]
        if cfg.autotune:
            groups.append({"params": [self.log_alpha]})
        self.optimizer = torch.optim.Adam(groups, lr=cfg.lr, fused=True)
        self.q_low = cfg.q_low if cfg.q_low is not None else -1.0 / (1.0 - cfg.gamma)

    @property
    def eval_actor(self) -> Actor:
        """The actor that acts deterministically: the Polyak average where there is one."""
        return self.actor_avg if self.actor_avg is not None else self.actor

    @property
    def alpha(self) -> torch.Tensor:
        return self.log_alpha.detach().exp()

    def _autocast(self):
        return torch.autocast(self.device.type, dtype=torch.bfloat16) if self.cfg.bf16 else nullcontext()

    # ------------------------------------------------------------------ losses
    @torch.no_grad()
    def td_target(self, b: dict[str, torch.Tensor]) -> torch.Tensor:
        """Soft TD target, clipped to [q_low, 0]; a timeout (mask 1) bootstraps, a termination does not."""
        a2, logp2, _ = self.actor(b["x2"])
        q2 = self.critic_target(b["x2"], a2).min(0).values - self.alpha * logp2
        y = b["r"] + self.cfg.gamma * b["mask"] * q2
        if self.cfg.clip_target:
            y = y.clamp(self.q_low, 0.0)
        return y

    def critic_loss(self, b: dict[str, torch.Tensor], q: torch.Tensor) -> torch.Tensor:
        """TD error of every critic against the clipped soft target."""
        return (q - self.td_target(b)).square().mean(1).sum()

    def actor_loss(self, logp: torch.Tensor, q_pi: torch.Tensor, pi: torch.Tensor) -> torch.Tensor:
        scale = self.cfg.rl_scale
        if self.cfg.q_normalize:
            scale = scale / q_pi.detach().abs().mean().clamp_min(1.0)
        loss = scale * (self.alpha * logp - q_pi).mean()
        if self.cfg.action_l2:
            loss = loss + self.cfg.action_l2 * pi.square().mean()
        return loss

    def alpha_loss(self, logp: torch.Tensor) -> torch.Tensor:
        return -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()

    # ------------------------------------------------------------------ update
    def update(self, batch: dict[str, torch.Tensor], terms: Sequence[LossTerm] = ()) -> dict[str, float]:
        """One gradient step of critics, actor, temperature and every extra term, from one backward."""
        with self._autocast():
            pi, logp, pi_mean = self.actor(batch["x"])
            q, q_pi = self.critic.forward_pair(batch["x"], batch["a"], pi)
            q_pi = q_pi.min(0).values
            loss_q = self.critic_loss(batch, q)
            loss_pi = self.actor_loss(logp, q_pi, pi)
            total = loss_q + loss_pi
            logs = {"loss_q": loss_q.item(), "loss_pi": loss_pi.item(), "q": q.detach().mean().item()}
            if self.cfg.autotune:
                total = total + self.alpha_loss(logp)
                logs["alpha"] = self.alpha.item()
            ctx = UpdateContext(self, batch, q, pi, pi_mean, logp, q_pi)
            term_opts = []
            for term in terms:
                loss, term_logs = term.loss(ctx)
                total = total + loss
                logs.update(term_logs)
                if term.optimizer is not None:
                    term_opts.append(term.optimizer)
        for opt in (self.optimizer, *term_opts):
            opt.zero_grad(set_to_none=True)
        total.backward()
        for opt in (self.optimizer, *term_opts):
            opt.step()
        self.soft_update()
        return logs

    @torch.no_grad()
    def soft_update(self) -> None:
        torch._foreach_lerp_(list(self.critic_target.parameters()), list(self.critic.parameters()), self.cfg.tau)
        if self.actor_avg is not None:
            torch._foreach_lerp_(list(self.actor_avg.parameters()), list(self.actor.parameters()), self.cfg.actor_avg)

    @torch.no_grad()
    def q_values(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """min over critics (B,), the score adaptive relabeling uses."""
        with self._autocast():
            return self.critic(x, a).min(0).values

    @torch.no_grad()
    def q_values_shared(self, x_shared: torch.Tensor, rows: torch.Tensor, x_own: torch.Tensor,
                        a: torch.Tensor) -> torch.Tensor:
        """:meth:`q_values` of the inputs [x_shared[rows], x_own] (see :meth:`TwinQ.forward_shared`)."""
        with self._autocast():
            return self.critic.forward_shared(x_shared, rows, x_own, a).min(0).values
