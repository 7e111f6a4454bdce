"""The robot's controllers (spec controllers.md): the emulated HCTL-1100 motion-control ICs
(`hctl1100`), the H-bridge, DC motor and gearbox (`motors`), the steppers (`stepper`,
`head_stepper`), the host's driver API (`host_api`) and the drive loop's linear design model
(`design`); numba configured once for the project (`compiled`: records and the cache). Each
compiled component owns one record its Python class is a view over."""
