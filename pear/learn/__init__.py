"""The learning core: SAC, the agents, buffers, imitation and margin terms, relabeling, configs and the
training loop. It reads demos through :mod:`pear.data` and steps :mod:`pear.envs`; it never runs an expert
or the CLI."""
