"""One run, SUMO's own merging, sweeps, the executors, comparisons and the optimiser."""
