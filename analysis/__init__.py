"""Post-processing shared by every engine: dump and thermo readers, observables, ensemble statistics.

It imports nothing from granbrown: figures and reports, which need the theory, live in granbrown.report."""
