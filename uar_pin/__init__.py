"""uar-pin: from a URDF to a tuned, verified, deployable controller for a hexarotor with a 2-DOF arm."""

from .dynamics.lagrange import lagrange_functions
from .robot.model import EULER_COORDINATES, ModelError, Robot, load_robot, rotor_geometry, validate_urdf
from .robot.params import ParameterError, VehicleParams, default_params, load_params
from .dynamics.twin import dynamics_functions, frame_functions

__all__ = [
    "EULER_COORDINATES",
    "ModelError",
    "ParameterError",
    "Robot",
    "VehicleParams",
    "default_params",
    "dynamics_functions",
    "frame_functions",
    "lagrange_functions",
    "load_params",
    "load_robot",
    "rotor_geometry",
    "validate_urdf",
]
__version__ = "0.1.0"
