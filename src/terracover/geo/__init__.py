"""Geographic sites: a metric frame for lon/lat maps, GeoTIFF rasters, maps placed in metres.

Needs the ``geo`` extra (``pip install 'terracover[geo]'``: pyproj and rasterio), imported only
when a frame transforms points or a GeoTIFF is read.
"""

from terracover.geo.frame import GEO_EXTRA, LONLAT, GeoFrame, check_lonlat
from terracover.geo.geotiff import GeoRaster, read_geotiff, write_geotiff

__all__ = [
    "GEO_EXTRA",
    "LONLAT",
    "GeoFrame",
    "GeoRaster",
    "check_lonlat",
    "read_geotiff",
    "write_geotiff",
]
