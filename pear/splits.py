"""The fixed configuration pool every environment draws from and its three splits, shared by the
environments (which own the pool), the dataset formats (which record each demo's split) and training
(which samples the train split)."""

SPLITS: tuple[str, ...] = ("train", "valid", "test")
#: configurations per split; the pool holds len(SPLITS) * SPLIT_SIZE distinct ones
SPLIT_SIZE = 100
POOL_SIZE = len(SPLITS) * SPLIT_SIZE
#: the largest seed of a collection or a run: seeds are non-negative and fit 32 bits (numpy, torch and the
#: envs' resets all take them)
MAX_SEED = 2**32 - 1
