"""The twin as an environment for controllers: a dm_env environment (envs/dm.py) with two
tasks (envs/tasks.py), and a Gymnasium adapter registered as ``SynchroDrive/ReachGoal-v0`` and
``SynchroDrive/Explore-v0``, with ``*Normalized-v0`` ids taking actions in [-1, 1] (envs/gym.py). Observations are what the robot's computer had,
read through its interface (twin/robot.py); actions go to the chips; ground truth only scores."""
