"""Structure-from-motion problems of other programs: BAL (``bal``) and Bundler's
``bundle.out`` with its ``list.txt`` (``bundler``), read into and written from one neutral
structure of arrays (``problem.SfmProblem``) in the files' own conventions (stated there),
and converted to and from a ``Block`` (``blocks``: where the conventions meet the block's)."""

from ba.block.io.sfm.bal import read_bal, write_bal
from ba.block.io.sfm.blocks import (
    IMAGE_SIZE_RULE,
    SFM_CALIBRATION,
    SfmImportSummary,
    block_from_sfm,
    read_bal_block,
    read_bundler_block,
    sfm_from_block,
    sfm_import_summary,
    write_bal_block,
    write_bundler_block,
)
from ba.block.io.sfm.bundler import read_bundler, write_bundler
from ba.block.io.sfm.problem import SfmProblem, SfmProblemError
from ba.block.io.sfm.tokens import SfmFormatError

__all__ = ["SfmFormatError", "SfmProblem", "SfmProblemError", "read_bal", "read_bundler", "write_bal",
           "write_bundler", "IMAGE_SIZE_RULE", "SFM_CALIBRATION", "SfmImportSummary", "block_from_sfm", "sfm_from_block",
           "sfm_import_summary", "read_bal_block", "write_bal_block", "read_bundler_block", "write_bundler_block"]
