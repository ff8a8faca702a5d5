"""Post-processing shared by every engine: observables, reduced units, figures."""
