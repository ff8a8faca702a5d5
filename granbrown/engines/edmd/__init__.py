"""Exact event-driven MD of inelastic hard disks and spheres (the paper's own MD method), in numba."""
