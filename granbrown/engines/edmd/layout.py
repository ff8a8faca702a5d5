"""Columns of the particle tables and fields of the cell slots.

Per particle (authoritative, row i is particle i):
P (float64, N × 8): position at the last update, velocity, last update time, diameter.
Q (float64, N × 4): mass, clock of the last collision, pending collision time, next crossing.
I (int32, N × 13): periodic image, collision count, near-collapse run, cell, slot in the cell,
pending partner and its count when predicted, crossing code, tracer flag (int32: 52 bytes a
particle instead of 104; a particle's collision count would need 2³¹ collisions to overflow).

Per cell (a copy of what a pair test reads, stored by cell so that scanning a cell is a loop
over contiguous floats): F (float64, cells × fields × capacity) holds, for the count[c]
particles of cell c, field by field, position, velocity, last update time, radius and particle
number. A crossing moves a particle by swap-remove and append.
"""
X, V, TU, DIAM = 0, 3, 6, 7
NP = 8
MASS, LAST, CT, XT = 0, 1, 2, 3
NQ = 4
IMG, CNT, RAPID, CELL, SLOT, CJ, CC, XD, TRACER = 0, 3, 4, 5, 8, 9, 10, 11, 12
NI = 13


def slot_fields(d):
    """Fields of a cell slot: position (d), velocity (d), update time, radius, particle number."""
    return 2 * d + 3
