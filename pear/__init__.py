"""PEAR: Primitive Enabled Adaptive Relabeling for hierarchical RL (algorithms, datasets, training)."""

__version__ = "0.1.0"
