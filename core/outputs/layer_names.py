"""Names of the result layers (no imports: the CLI's --help reads them)."""

LAYER_NAMES = ("profiles", "alignments", "ellipses", "vectors", "benchmarks")
