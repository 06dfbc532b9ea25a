"""Output writers of growshell: atomic output directory, CSV/NPZ/JSON tables, VTU.

Pure functions on numpy arrays; nothing here depends on the geometry or growth modules.
"""

from growshell.io.atomic import MARKER, OutputExistsError, atomic_output_dir, check_new_file, check_output_dir, write_new_file
from growshell.io.tables import (
    GROWTH_COLUMNS,
    TableFormatError,
    read_growth_table,
    write_grid_tables,
    write_growth_table,
    write_json,
)
from growshell.io.vtk import write_structured_surface_vtu, write_surfaces_vtu

__all__ = [
    "GROWTH_COLUMNS",
    "MARKER",
    "OutputExistsError",
    "TableFormatError",
    "atomic_output_dir",
    "check_new_file",
    "check_output_dir",
    "read_growth_table",
    "write_grid_tables",
    "write_growth_table",
    "write_json",
    "write_new_file",
    "write_structured_surface_vtu",
    "write_surfaces_vtu",
]
