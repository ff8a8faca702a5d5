"""Opening a LAMMPS text dump, plain or compressed, and reading the layout of its frames.

A dump is opened as one binary stream: gzip (`dump custom/gz`, or `gzip` afterwards), bzip2
and xz are recognised by their magic bytes, whatever the file is called, and decompressed
as they are read. Everything that is not a text dump fails here, in one line that names
the file.
"""
from __future__ import annotations

import bz2
import gzip
import lzma
import warnings
import zlib
from dataclasses import dataclass
from pathlib import Path

from .errors import DumpError

#: magic bytes → (name, opener) of the compressions the standard library streams
COMPRESSIONS = {b"\x1f\x8b": ("gzip", gzip.open), b"BZh": ("bzip2", bz2.open),
                b"\xfd7zXZ\x00": ("xz", lzma.open)}
ZSTD_MAGIC = b"\x28\xb5\x2f\xfd"
#: what a damaged compressed stream raises while it is read
STREAM_ERRORS = (EOFError, OSError, zlib.error, lzma.LZMAError)


def compression(path) -> str | None:
    """'gzip', 'bzip2', 'xz' or None (plain), from the first bytes of the file."""
    head = _head_bytes(path)
    if head.startswith(ZSTD_MAGIC):
        raise DumpError(f"{path}: zstd-compressed; decompress it first (zstd -d {Path(path).name})")
    return next((name for magic, (name, _) in COMPRESSIONS.items() if head.startswith(magic)), None)


def open_stream(path):
    """The dump's bytes as a stream, decompressed on the fly (never whole in memory)."""
    head = _head_bytes(path)
    for magic, (_, opener) in COMPRESSIONS.items():
        if head.startswith(magic):
            return opener(path, "rb")
    compression(path)                 # raises for the compressions it names
    return open(path, "rb")


def _head_bytes(path):
    path = Path(path)
    if path.is_dir():
        raise DumpError(f"{path}: is a directory, not a dump file")
    if not path.is_file():
        raise DumpError(f"{path}: no such dump file")
    with open(path, "rb") as fh:
        head = fh.read(8)
    if not head:
        raise DumpError(f"{path}: empty file")
    return head


@dataclass(frozen=True)
class Layout:
    """What every frame of a dump is expected to look like, read from its first frame."""
    header_lines: int         # lines from ITEM: TIMESTEP to ITEM: ATOMS, inclusive
    box_line: int             # index of the ITEM: BOX BOUNDS line in the header
    n_atoms: int
    columns: tuple            # names after ITEM: ATOMS

    @property
    def lines_per_frame(self):
        return self.header_lines + self.n_atoms


def read_layout(path) -> Layout:
    """Read the first frame's header; every way it can be wrong is a DumpError."""
    try:
        with open_stream(path) as fh:
            raw = [fh.readline(4096) for _ in range(16)]
    except EOFError:
        raise DumpError(f"{path}: the compressed stream ends early, before its first frame's header (a dump cut "
                        "short, or still being written)") from None
    except STREAM_ERRORS as err:
        raise DumpError(f"{path}: the compressed stream cannot be read ({err})") from None
    try:
        lines = [line.decode("ascii").rstrip("\r\n") for line in raw]
    except UnicodeDecodeError:
        raise DumpError(f"{path}: not a LAMMPS text dump (binary data in its first lines; a binary dump is "
                        "converted with LAMMPS's tools/binary2txt)") from None
    if not lines[0].startswith("ITEM: TIMESTEP"):
        raise DumpError(f"{path}: not a LAMMPS dump (first line {lines[0][:40]!r}, expected 'ITEM: TIMESTEP')")
    items = {}
    for k, line in enumerate(lines):           # the first frame's header, up to ITEM: ATOMS
        if line.startswith("ITEM:") and len(line.split()) > 1:
            items.setdefault(line.split()[1], k)
            if line.split()[1] == "ATOMS":
                break
    for item in ("NUMBER", "BOX", "ATOMS"):
        if item not in items:
            raise DumpError(f"{path}: the first frame has no 'ITEM: {item}' line in its header")
    box = lines[items["BOX"]]
    if "xy" in box.split():
        raise DumpError(f"{path}: a triclinic box ({box.strip()}); only orthogonal boxes are supported")
    try:
        n_atoms = int(lines[items["NUMBER"] + 1])
        int(lines[items["TIMESTEP"] + 1])
    except ValueError:
        raise DumpError(f"{path}: the first frame's header has a non-integer step or atom count") from None
    if n_atoms <= 0:
        raise DumpError(f"{path}: the first frame has no atoms")
    return Layout(header_lines=items["ATOMS"] + 1, box_line=items["BOX"], n_atoms=n_atoms,
                  columns=tuple(lines[items["ATOMS"]].split()[2:]))


def frame_chunks(path, size=1 << 25, cut=None):
    """The decompressed dump in blocks of about `size` bytes, each ending where a frame begins
    (the last block ends at the end of the file). A compressed stream cut short (a dump still
    being written) gives everything that decodes before the cut, and appends the path to the
    list `cut` (or warns, without one)."""
    marker = b"\nITEM: TIMESTEP"
    rest, pieces, held = b"", [], 0
    try:
        with open_stream(path) as fh:
            # read1: one decompression call at a time, so a stream that ends early loses nothing
            # that decoded before the cut (read() drops what it held when the end comes mid-call)
            while piece := fh.read1(min(size, 1 << 16)):
                pieces.append(piece)
                held += len(piece)
                if held < size:
                    continue
                data = b"".join([rest, *pieces])
                pieces, held = [], 0
                at = data.rfind(marker)
                if at < 0:
                    rest = data
                    continue
                yield data[:at + 1]
                rest = data[at + 1:]
    except EOFError:
        if cut is None:
            warnings.warn(f"{path}: the compressed stream ends early; the frames before the cut are kept")
        else:
            cut.append(str(path))
        # a line the cut ends may hold a number cut short ("0.12" of "0.125"): it is not used
        rest = b"".join([rest, *pieces])
        rest, pieces = rest[:rest.rfind(b"\n") + 1], []
    except STREAM_ERRORS as err:
        raise DumpError(f"{path}: the compressed stream is damaged ({err})") from None
    rest = b"".join([rest, *pieces])
    if rest:
        yield rest
