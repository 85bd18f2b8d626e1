"""Bring your own hexapod model: import a URDF of another convention (ROS, CAD exports) with a
closures file in the convention of Gepetto's example-parallel-robots.

:func:`import_urdf` identifies the 42-parameter geometry from the model itself (its closed-chain
assembly, its joint axes and limits); :func:`write_geometry_yaml` writes it with comments saying
where each value came from; :class:`ImportedModel` keeps the user's model for the viewer.
"""

from gough_pin.kinematics.model_import.closed_chain import AssemblyResult, ClosedChain, Closure
from gough_pin.kinematics.model_import.closures_file import ClosuresFile, read_closures
from gough_pin.kinematics.model_import.geometry_yaml import geometry_yaml_text, write_geometry_yaml
from gough_pin.kinematics.model_import.importer import ImportedModel, ImportWarning, import_urdf

__all__ = [
    "AssemblyResult",
    "ClosedChain",
    "Closure",
    "ClosuresFile",
    "ImportWarning",
    "ImportedModel",
    "geometry_yaml_text",
    "import_urdf",
    "read_closures",
    "write_geometry_yaml",
]
