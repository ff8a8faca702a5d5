"""Columns of the particle tables: one row per particle (array of structures), the fields every
pair test reads in one 64-byte row, the rest beside it.

P (float64, N × 8): position at the last update, velocity, last update time, diameter.
Q (float64, N × 4): mass, clock of the last collision, pending collision time, next crossing.
I (int64, N × 12): periodic image, collision count, near-collapse run, cell, previous in the
cell list, pending partner and its count when predicted, crossing code, tracer flag.
Beside them: nxt (next in the cell list), key and where (the calendar), heap, head (per cell)
and nbr (per cell, its 3^d neighbour cells).
"""
X, V, TU, DIAM = 0, 3, 6, 7
NP = 8
MASS, LAST, CT, XT = 0, 1, 2, 3
NQ = 4
IMG, CNT, RAPID, CELL, PRV, CJ, CC, XD, TRACER = 0, 3, 4, 5, 8, 9, 10, 11, 12
NI = 13
