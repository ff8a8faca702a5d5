"""LAMMPS input files of the MD engine (package data, so an installed granbrown finds them)."""
