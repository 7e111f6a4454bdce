"""The runtime: physics, chips, motors and sensors on one clock, assembled from components
(``twin/components.py``, the built-in parts ``twin/parts.py``) that publish on an event bus
(``twin/events.py``), the host, the twin's three faces
(the robot's interface ``twin/robot.py``, the bench's ``twin/hardware.py``, the experimenter's
``twin/experimenter.py``), the SI Python API (``twin/api.py``), recording, bench, viewer and
rendering (``twin/README.md``)."""

import model  # noqa: F401  (the model layer chooses MuJoCo's GL backend before twin's modules import mujoco)
