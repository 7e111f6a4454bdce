"""The reports: the main job (`twin reproduce`), the report's own sections (`front_matter`, the
model table worded once for the report and the README), the chapters assembled from the
experiments' own report sections, `--full`'s distributions and per-visit error bands,
`summary.json` (every headline figure with where it came from) and the README's tables laid
out from it: each row worded once where its figures are made (the experiments' declared
comparisons and side-by-side tables, the design's and the calibration's rows, the bands' and
the distributions'), the same words as the report's."""
