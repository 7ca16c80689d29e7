"""Robot models from URDF, xacro and SRDL: kinematics, laser pose, height band and footprint.

What lives where:

- :mod:`.loader` -- :func:`load_robot`, one entry point for ``.urdf``, ``.xacro`` and
  ``.owl``/``.srdl`` files (recognised by content);
- :mod:`.urdf` -- :func:`parse_urdf`; :mod:`._xacro` -- xacro expansion;
- :mod:`.srdl_write` -- :func:`write_srdl`; :mod:`.srdl_read` -- :func:`srdl_link_pose` (RoboEarth's
  chain rule) and the findings about KnowRob's SRDL; :mod:`.srdl_model` -- :func:`parse_srdl`;
  :mod:`.vocabulary` -- the SRDL terms, including mapyard's ``myr:`` vocabulary;
- :mod:`.model` -- :class:`RobotModel` and :class:`Link`; :mod:`.kinematics` -- :class:`Joint` and
  forward kinematics; :mod:`.collision` -- shapes and their exact bounds; :mod:`.mesh` -- mesh
  files (STL, OBJ, Collada) and ``package://`` lookup;
- :mod:`.summary` -- :func:`robot_summary` for front ends; :mod:`._xml` -- hostile-input-safe XML.

All poses are ``T_root_link`` in the root link's frame (REP 103, metres, radians); URDF ``rpy``
means ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
"""

from mapyard.robot._xml import DEFAULT_MAX_BYTES
from mapyard.robot.collision import Box, Collision, Cylinder, Mesh, Shape, Sphere
from mapyard.robot.kinematics import JOINT_TYPES, Joint, JointType, Mimic
from mapyard.robot.loader import load_robot
from mapyard.robot.mesh import read_mesh_vertices, resolve_mesh_path
from mapyard.robot.model import Link, RobotModel
from mapyard.robot.srdl_model import parse_srdl
from mapyard.robot.srdl_read import srdl_link_pose
from mapyard.robot.srdl_write import write_srdl
from mapyard.robot.summary import robot_summary
from mapyard.robot.urdf import parse_urdf

__all__ = [
    "DEFAULT_MAX_BYTES",
    "JOINT_TYPES",
    "Box",
    "Collision",
    "Cylinder",
    "Joint",
    "JointType",
    "Link",
    "Mesh",
    "Mimic",
    "RobotModel",
    "Shape",
    "Sphere",
    "load_robot",
    "parse_srdl",
    "parse_urdf",
    "read_mesh_vertices",
    "resolve_mesh_path",
    "robot_summary",
    "srdl_link_pose",
    "write_srdl",
]
