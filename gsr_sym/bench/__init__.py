"""GSR-Bench: the asset catalogue, the 180-task generator, task families, environment and runner."""
