"""ZPT Workbook library: zero-shot pose transfer for unrigged stylized 3D characters.

Importing this package is cheap: heavy or optional dependencies (torch, pyvista, anny,
pygltflib) are imported inside the functions that need them.
"""

__version__ = "0.1.0"

from zpt_lib.character import Character, MeshError  # noqa: E402,F401
