"""The reports: the main job (`twin reproduce`), the chapters assembled from the experiments'
own report sections, `summary.json` (every headline figure with where it came from) and the
README's tables rendered from it."""
