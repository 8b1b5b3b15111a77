"""ba: photogrammetric bundle block adjustment on the collinearity equations.

The geometry core (``ba.rotation``, ``ba.camera``, ``ba.collinearity``) is numpy only and
importable without gtsam; the factor graph lives in the modules that build and solve it.
Conventions (frames, rotation sequences, units, pixel origin) are those of the README's
Conventions section; every conversion to another program's convention happens at the
boundary where its data enter or leave the package.
"""

__version__ = "0.1.0"
