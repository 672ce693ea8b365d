"""Record a format-2 checkpoint with erl_sb3 at commit 2b4ba60 (run it there: `python record.py <dir>`): a MERL from Python after 2
generations, and the metrics rows of 2 more generations run straight on from it."""

import csv
import sys
from pathlib import Path

import torch

from erl_sb3 import MERL, MOPBSEnv, MultiHeadDQN, make_scenario
from erl_sb3.ea import EAConfig

out = Path(sys.argv[1])
env = MOPBSEnv(scenario=make_scenario("paper_flags", horizon=30), reward="l2")
model = MultiHeadDQN(
    "MlpPolicy",
    env,
    policy_kwargs={"net_arch": [16]},
    gradient_steps=5,
    batch_size=32,
    buffer_size=5000,
    learning_starts=0,
    seed=1,
)
merl = MERL(model, env, ea=EAConfig(population_size=8, elites=2, reach_bonus=0.5), learner="persistent")
merl.learn(2)
merl.save(out)
rows = []
merl.learn(2, callback=lambda m, row: rows.append(row))
with open(out / "straight_metrics.csv", "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=[k for k in rows[0] if k not in ("generation_seconds", "wall_time")])
    w.writeheader()
    w.writerows([{k: r[k] for k in w.fieldnames} for r in rows])
print(torch.load(out / "checkpoint.pt", weights_only=False)["format"])
