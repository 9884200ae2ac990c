"""The point-cloud operations on dask arrays: :mod:`quatkit.pointcloud.dask`, under its
short name. Needs the optional ``dask`` package (``pip install 'quatkit[dask]'``)."""

from .pointcloud.dask import *  # noqa: F403
from .pointcloud.dask import __all__ as __all__
