"""Columns of the particle tables and fields of the cell slots.

Per particle (authoritative, row i is particle i):
P (float64, N × 8): position at the last update, velocity, last update time, diameter.
Q (float64, N × 5): mass, clock of the last collision, pending collision time, next crossing,
the runner-up collision's time (d = 3).
I (int32, N × 16): periodic image, collision count, near-collapse run, cell, slot in the cell
(d = 3: the next particle of the cell), pending partner and its count when predicted, crossing
code, tracer flag, the previous particle of the cell (d = 3), the runner-up partner and its count
(d = 3) (int32: 64 bytes a particle instead of 128; a particle's collision count would need 2³¹
collisions to overflow).

Per cell (a copy of what a pair test reads, stored by cell so that scanning a cell is a loop
over contiguous floats): F (float64, cells × fields × capacity) holds, for the count[c]
particles of cell c, field by field, position, velocity, last update time, radius and particle
number. A crossing moves a particle by swap-remove and append.

In d = 3 the cells are doubly linked lists over the rows of P instead (count[c]: the first
particle of cell c, −1 if empty; I[:, NEXT] and I[:, PREV]): at the occupancies a 3D gas runs
(0.2–1 particle a cell) a slot block is mostly padding, and P's 64-byte rows are what a pair test
reads anyway (cells.py).
"""
X, V, TU, DIAM = 0, 3, 6, 7
NP = 8
MASS, LAST, CT, XT, CT2 = 0, 1, 2, 3, 4
NQ = 5
IMG, CNT, RAPID, CELL, SLOT, CJ, CC, XD, TRACER, PREV, CJ2, CC2 = 0, 3, 4, 5, 8, 9, 10, 11, 12, 13, 14, 15
NI = 16
#: in d = 3 a cell is a linked list over P (cells.py): SLOT holds the next particle of the cell
NEXT = SLOT


def slot_fields(d):
    """Fields of a cell slot: position (d), velocity (d), update time, radius, particle number."""
    return 2 * d + 3
