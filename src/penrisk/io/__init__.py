"""Writing results: atomic files, netCDF through h5netcdf."""

from penrisk.io.files import atomic_path, write_json, write_netcdf

__all__ = ["atomic_path", "write_json", "write_netcdf"]
