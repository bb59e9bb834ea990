"""Controller files of section 4: the 1 ms reference file and the coefficient file.

The trajectory reaches the robot's controller as an ASCII file in one of the
paper's two layouts (section 4): the **reference file**, one line per
controller tick with the positions and velocities of the four joints, and the
**coefficient file**, one line per segment with each joint's polynomial and
the segment's duration.  Both carry, before the data, ``#`` lines (so that
``numpy.loadtxt`` still reads the data alone) with the format, the columns
and units, the row count, the method and its parameters, the robot, the
partner file of a pair and two CRC-32s; ``bare=True`` writes the paper's
matrix alone.  The full specification, for whoever writes a controller, is
``docs/controller-files.md``.

Reading is verifying (the paper's step a, "leitura e verificação da
integridade do arquivo de dados"): the readers return data only from a file
that passes every check, and otherwise raise :class:`ControllerFileError`
naming the line and the reason.  The writers check their own output with the
same rules before it replaces anything, so they never write a file that their
reader would refuse, and they write atomically.

Modules, by concept:

``layout``
    columns, units, the fixed-width numbers of the data lines;
``header``
    the ``#`` header: its keys, written and strictly read;
``integration``
    a reference file's positions against its integrated velocities;
``integrity``
    what a writable trajectory is, a coefficient file's joins and times, limits;
``io``
    bounded reading, atomic writing;
``reference``, ``coefficients``
    the two writers and readers;
``pair``
    the two files written and read as a pair, and :func:`detect_layout`.
"""

from .coefficients import read_coefficient_file, write_coefficient_file
from .errors import ControllerFileError
from .layout import (COEFFICIENT_FORMAT, MAX_COEFFICIENT_ROWS, MAX_DEGREE, MAX_REFERENCE_ROWS,
                     REFERENCE_FORMAT)
from .pair import (COEFFICIENT_NAME, REFERENCE_NAME, ControllerFiles, detect_layout,
                   read_controller_files, write_controller_files)
from .reference import ReferenceData, read_reference_file, write_reference_file

__all__ = [
    "ControllerFileError",
    "ReferenceData",
    "write_reference_file",
    "read_reference_file",
    "write_coefficient_file",
    "read_coefficient_file",
    "write_controller_files",
    "read_controller_files",
    "ControllerFiles",
    "detect_layout",
    "REFERENCE_FORMAT",
    "COEFFICIENT_FORMAT",
    "REFERENCE_NAME",
    "COEFFICIENT_NAME",
    "MAX_DEGREE",
    "MAX_REFERENCE_ROWS",
    "MAX_COEFFICIENT_ROWS",
]
