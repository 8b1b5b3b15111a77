"""The files a block comes from and goes to: ``blockfile`` (ba's block folder format),
``dbat`` (DBAT's and PhotoModeler's files) and ``dbat_datasets`` (DBAT's blocks as ba datasets),
``colmap`` (the block as a ``pycolmap.Reconstruction``), ``sfm`` (BAL and Bundler problems as
arrays), ``orientations`` (Metashape's and Pix4D's exterior orientation exports), ``text``
(every input file's decoding), ``atomic`` (outputs written whole)."""

from ba.block.io.colmap import read_colmap, write_colmap
from ba.block.io.sfm import read_bal_block, read_bundler_block, write_bal_block, write_bundler_block

__all__ = ["read_colmap", "write_colmap", "read_bal_block", "read_bundler_block", "write_bal_block", "write_bundler_block"]
