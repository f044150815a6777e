"""Input/output at the edge of the package: case files, tables, output folders, exports."""
