"""The controller on a robot's computer: C code generated from a scenario (``besselnav export-c``).

See :mod:`besselnav.embedded.export_c` and ``docs/embedded.md``.
"""

from .export_c import ExportSpec, export_spec, render, write_export

__all__ = ["ExportSpec", "export_spec", "render", "write_export"]
