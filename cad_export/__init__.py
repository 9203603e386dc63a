"""STEP/IGES writing and reading (millimetres) and build123d/cadquery bridges.

Imports only OCP, so it works with build123d's OCP 8.0 and with cadquery's OCP 7.9.
"""

from .bridges import to_build123d, to_cadquery
from .writers import SCHEMAS, as_shape, read_faces, topods_cast, write_iges, write_step

__all__ = ["SCHEMAS", "as_shape", "read_faces", "to_build123d", "to_cadquery", "topods_cast",
           "write_iges", "write_step"]
