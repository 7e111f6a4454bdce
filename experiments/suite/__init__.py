"""The experiments, one module each; every module registers its experiments with
``experiments.registry.SUITE.add`` when it is imported (the registry imports them all)."""
