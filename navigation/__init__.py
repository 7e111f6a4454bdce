"""The robot's software (spec algorithms.md), which sees the robot only through its interface
(twin/robot.py): the extrapolative topological map (`topomap`), A* (`astar`), coverage
(`coverage`), the behaviours and their fusion (`behaviours`), odometric correction
(`correction`), active linking (`linking`), the explorer (`explorer`), the exhaustive mesh
search (`mesh_search`), the growing cell structure of Ch 4 (`gcs`); `onboard/` holds what
runs on the robot each sensing round (sensing, behaviour, mapping, node visiting, the
magnetometer's calibration)."""
