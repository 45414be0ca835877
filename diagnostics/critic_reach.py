"""How far does a run's low-level critic think the demo states ahead are? The adaptive relabeler's view.

For every demo state s_i of a run's demos and each later state s_{i+k} (k = 1..K), the relabeler's own
score (``HierarchicalAgent.subgoal_scorer``: min twin Q_L(s_i, ag(s_{i+k}), a)) read as steps of reach
under rewards of -1 per step, k_hat = log(1 + (1 - gamma) Q) / log(gamma) (``pear.learn.relabel.reach_steps``,
the inverse of its ``reach_threshold``). A critic whose k_hat grows faster than k cuts demos finer; with
``relabel_reach`` R the relabeler cuts before the first k whose k_hat exceeds R. Where the very next state
is already out of reach (k = 1), the profile also says where in the demos those states lie (share per
tenth of the demo) and how far the achieved goal moves in that step against the other steps. Usage:

    python diagnostics/critic_reach.py runs/pear-bc-bin-adaptive-s0 [--ahead 30] [--json out.json]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from pear.learn.relabel import reach_steps
from pear.learn.trainer import load_run


def reach_profile(run: str, ahead: int) -> dict:
    """Median and quartiles of k_hat per k, over every (demo, start state) with k states left in its demo,
    and the share of those whose k_hat exceeds the run's ``relabel_reach`` (where it has one)."""
    trainer, cfg = load_run(run)
    agent = trainer.agent
    if not getattr(agent, "demos", None):
        raise SystemExit(f"{run}: needs a hierarchical run with its demo file")
    score_many = agent.subgoal_scorer()
    requests = [(d, i, np.arange(i + 1, min(len(demo), i + 1 + ahead)))
                for d, demo in enumerate(agent.demos) for i in range(len(demo) - 1)]
    k_hat = [reach_steps(q, cfg.sac.gamma) for q in score_many(requests)]
    reach = cfg.relabel.reach
    rows = []
    for k in range(1, ahead + 1):
        at_k = np.array([v[k - 1] for v in k_hat if len(v) >= k])
        if not at_k.size:
            break
        q1, med, q3 = np.percentile(at_k, [25, 50, 75])
        rows.append({"k": k, "n": int(at_k.size), "k_hat_median": round(float(med), 2),
                     "k_hat_q1": round(float(q1), 2), "k_hat_q3": round(float(q3), 2),
                     "over_reach": round(float(np.mean(at_k > reach)), 3) if reach > 0 else None})
    out = {"run": run, "gamma": cfg.sac.gamma, "relabel_reach": reach, "c": agent.spec.c, "rows": rows}
    if reach > 0:
        next_out = np.array([v[0] > reach for v in k_hat])
        where = np.array([i / (len(agent.demos[d]) - 1) for d, i, _ in requests])
        moved = np.concatenate([np.linalg.norm(np.diff(demo.ag, axis=0), axis=1) for demo in agent.demos])
        mean = lambda x: round(float(x.mean()), 5) if x.size else None
        out["next_state_out_of_reach"] = {
            "share": round(float(next_out.mean()), 3),
            "per_tenth_of_demo": np.histogram(where[next_out], bins=10, range=(0, 1))[0].tolist(),
            "ag_step_there": mean(moved[next_out]), "ag_step_elsewhere": mean(moved[~next_out])}
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", help="run folder of a hierarchical run with demos (its checkpoint and demo file)")
    p.add_argument("--ahead", type=int, default=30, help="largest k: states ahead of each start state")
    p.add_argument("--json", help="also write the profile to this JSON file")
    args = p.parse_args()
    torch.set_num_threads(1)
    out = reach_profile(args.run, args.ahead)
    print(f"{args.run}: gamma {out['gamma']}, relabel_reach {out['relabel_reach']}, c {out['c']}")
    print("   k   median k_hat (quartiles)   share over the reach")
    for r in out["rows"]:
        over = "" if r["over_reach"] is None else f"{r['over_reach']:.2f}"
        print(f"{r['k']:>4}   {r['k_hat_median']:>7.1f} ({r['k_hat_q1']:.1f}–{r['k_hat_q3']:.1f})   {over:>14}")
    if "next_state_out_of_reach" in out:
        n = out["next_state_out_of_reach"]
        print(f"next state out of reach: {n['share']:.2f} of the demo states, per tenth of the demo "
              f"{n['per_tenth_of_demo']}; achieved goal moves {n['ag_step_there']} there, "
              f"{n['ag_step_elsewhere']} per step elsewhere")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
