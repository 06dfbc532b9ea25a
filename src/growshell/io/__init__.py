"""Output writers of growshell: atomic output directory, CSV/NPZ/JSON tables, VTU.

The names here are the file formats and the output-directory rules, of numpy arrays and
dicts only (:mod:`~growshell.io.atomic`, :mod:`~growshell.io.tables`, :mod:`~growshell.io.vtk`);
they import nothing of growshell but its errors, so every layer above writes through them: the
files of a design are :mod:`growshell.growth.design_files` (formula case) and
:mod:`growshell.growth.mesh_design_files` (mesh case), written by ``Design.save`` and
``MeshDesign.save``; a simulation's are :mod:`growshell.fem.outputs.formula`.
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
