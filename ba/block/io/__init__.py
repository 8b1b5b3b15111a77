"""The files a block comes from and goes to: ``blockfile`` (ba's block folder format),
``dbat`` (DBAT's and PhotoModeler's files) and ``dbat_datasets`` (DBAT's blocks as ba datasets),
``colmap`` (COLMAP's sparse models through pycolmap), ``sfm`` (BAL and Bundler problems),
``orientations`` (Metashape's and Pix4D's exterior orientation exports), ``control`` (ground
control files), ``ply`` (points), ``text`` (every input file's decoding), ``atomic`` (outputs
written whole).

The readers and writers of other programs' reconstructions are here by name, per format:
``read_colmap``/``write_colmap``, ``read_bal_block``/``write_bal_block``,
``read_bundler_block``/``write_bundler_block``; each is imported where it is first asked for,
so that reading a block folder does not load the COLMAP and BAL modules."""

from __future__ import annotations

from importlib import import_module
from typing import Any

__all__ = ["read_colmap", "write_colmap", "read_bal_block", "read_bundler_block", "write_bal_block", "write_bundler_block"]

_HOME = {"read_colmap": "ba.block.io.colmap", "write_colmap": "ba.block.io.colmap", "read_bal_block": "ba.block.io.sfm",
         "write_bal_block": "ba.block.io.sfm", "read_bundler_block": "ba.block.io.sfm",
         "write_bundler_block": "ba.block.io.sfm"}


def __getattr__(name: str) -> Any:
    if name in _HOME:
        return getattr(import_module(_HOME[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
