"""Kernels of the scipy-compatible layer (:mod:`quatkit.scipy`): what its objects need
beyond the functional API's kernels."""
