"""Performance measurements, each a ``bilateral-bench`` subcommand or a section of one: speed (``perf``:
the env beside the physics floor, peak memory), fuzzy (the vectorised inference beside scikit-fuzzy),
recording (the cost of a rerun recording) and scaleout (``perf-ray``: Ray beside the local pool)."""
