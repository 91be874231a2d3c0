"""Co-simulation master, experiments and reports for the planar arm FMUs (Chapter V)."""
