"""LAMMPS coordinate conventions, and turning any of them into unwrapped positions.

LAMMPS writes positions as `xu` (unwrapped), `xsu` (scaled unwrapped), `x` or `xs` (wrapped
into the box, real or scaled), the wrapped ones usually with image flags `ix iy iz`; the
unwrapped position is then x + ix·L, or lo + (xs + ix)·L. Wrapped positions without image
flags can only be unwrapped by the nearest image between consecutive frames, which is right
only while no atom moves more than L/2 between two frames: that is done on request alone.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .errors import DumpError

#: (suffix of the column names, scaled, wrapped), in order of preference
CONVENTIONS = (("u", False, False), ("su", True, False), ("", False, True), ("s", True, True))
#: a step longer than this fraction of the box between two frames makes nearest-image unwrapping suspect
NEAREST_WARN_FRACTION = 0.25


@dataclass(frozen=True)
class Convention:
    """Which columns hold what: indices into the dump's atom columns."""
    position: tuple       # 2 or 3 column indices (x, y[, z])
    scaled: bool
    wrapped: bool
    images: tuple | None  # ix iy [iz] column indices, or None
    velocity: tuple | None
    id: int
    type: int | None

    @property
    def kind(self):
        """What the columns are, whatever their order."""
        return (len(self.position), self.scaled, self.wrapped, self.images is not None, self.velocity is not None)

    @property
    def name(self):
        kind = ("scaled " if self.scaled else "") + ("wrapped" if self.wrapped else "unwrapped")
        return kind + (" with image flags" if self.images else "")


def choose(columns, path, unwrap=None) -> Convention:
    """The best convention the columns allow; `unwrap='nearest'` admits wrapped positions
    without image flags."""
    index = {name: k for k, name in enumerate(columns)}
    if "id" not in index:
        raise DumpError(f"{path}: no id column (have {' '.join(columns)}); atoms cannot be followed between frames")
    velocity = _axes(index, ("vx", "vy", "vz"))
    images = _axes(index, ("ix", "iy", "iz"))
    for suffix, scaled, wrapped in CONVENTIONS:
        position = _axes(index, tuple(axis + suffix for axis in "xyz"))
        if position is None:
            continue
        if wrapped and images is None and unwrap != "nearest":
            continue
        if images is not None and len(images) < len(position):
            images = None
        return Convention(position=position, scaled=scaled, wrapped=wrapped,
                          images=images[:len(position)] if wrapped and images else None,
                          velocity=velocity, id=index["id"], type=index.get("type"))
    wrapped_only = [s for s, _, w in CONVENTIONS if w and _axes(index, tuple(a + s for a in "xyz"))]
    if wrapped_only:
        raise DumpError(f"{path}: wrapped positions ({' '.join(a + wrapped_only[0] for a in 'xy')} ...) without "
                        "image flags ix iy iz; dump xu yu zu or the image flags, or unwrap by the nearest image "
                        "between frames (--unwrap nearest), which is right only while no atom moves L/2 between frames")
    raise DumpError(f"{path}: no position columns (have {' '.join(columns)}); need xu yu [zu], xsu ysu [zsu], "
                    "x y [z] or xs ys [zs] with ix iy [iz]")


def _axes(index, names):
    """Column indices of x, y[, z]-like names: x and y must be there, z may not (2D)."""
    if names[0] not in index or names[1] not in index:
        return None
    return tuple(index[n] for n in names if n in index)


def unwrapped(positions, images, lo, length, conv: Convention):
    """Unwrapped positions (F, n, 3) from the columns as read (F, n, k), the images, and the
    box's lower bounds and lengths per frame (F, 3)."""
    frames, n, k = positions.shape
    out = np.zeros((frames, n, 3))
    for a in range(k):
        x = positions[..., a]
        lo_a, length_a = lo[:, a, None], length[:, a, None]
        if conv.scaled:
            x = lo_a + x * length_a
        if images is not None:
            x = x + images[..., a] * length_a
        out[..., a] = x
    return out


def unwrap_nearest(positions, length, path):
    """Nearest-image unwrapping of wrapped positions between consecutive frames, in place order."""
    if positions.shape[0] < 2:
        return positions
    step = np.diff(positions, axis=0)
    box = length[1:, None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        jumps = np.where(box > 0, np.round(step / np.where(box > 0, box, 1.0)), 0.0)
    step -= jumps * box
    largest = float(np.max(np.abs(step) / np.where(box > 0, box, np.inf)))
    if largest > NEAREST_WARN_FRACTION:
        warnings.warn(f"{path}: nearest-image unwrapping: an atom moves {largest:.2f} L between two frames "
                      f"(more than {NEAREST_WARN_FRACTION} L); its unwrapped path may be wrong. Dump image flags "
                      "or write frames more often")
    out = np.empty_like(positions)
    out[0] = positions[0]
    np.cumsum(step, axis=0, out=out[1:])
    out[1:] += positions[0]
    return out
