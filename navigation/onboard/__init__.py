"""The robot's software that runs on its own computer: the sensor vector's upkeep, the chip
driving, the behaviour hook, the mapping behaviours, the node-visiting state machine and the
magnetometer's calibration. It sees the robot only through :class:`twin.robot.RobotInterface`
(the sensor vector, the odometry, the chips, the head, the clock), never the twin's ground truth
or MuJoCo's state (tests/test_layers.py)."""
