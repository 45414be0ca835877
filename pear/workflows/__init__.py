"""Workflows that combine the parts: demo collection (envs + experts + data), sweeps of training jobs,
reports over run folders and the speed benchmarks of the learning core."""
