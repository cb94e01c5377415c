"""The seed paper's experiments (docs/design.md §8): PPO, PPO-Lagrangian, online cost models
(Dalal's linear model and the ReLU network f(s, a)), the safety layers `none`, `linear` and
`nonlinear` over batches of Safety Gym environments from the `constellation` module, the
Table 1 and Figure 1 pipelines, and resumable shards.

Run with Debian's /usr/bin/python3 (python3-torch 1.13 CPU, python3-numpy, python3-matplotlib).
"""
SCHEMA_VERSION = 1
