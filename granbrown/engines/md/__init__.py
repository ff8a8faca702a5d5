"""Molecular dynamics with LAMMPS (GRANULAR package) through the `lammps` Python module."""
