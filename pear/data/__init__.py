"""Dataset formats and the choice between them: HDF5 (robomimic layout, the primary format), LeRobot v3.0
and Minari. Every reader and writer of demos lives here; nothing here knows an algorithm."""
