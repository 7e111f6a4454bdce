"""The experiments: one self-registering module per protocol of the thesis in `suite/`
(Chapters 4 and 5 on the 2-D simulator, Chapters 7 and 8 on the twin; spec experiments.md),
each with a typed result, its report section, its comparisons with the thesis (`figures`) and
quick and full options; the runner and its output folders, run specs and overrides, the engines
(a process pool or Ray) and sweeps."""
